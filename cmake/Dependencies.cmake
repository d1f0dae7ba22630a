# Every third-party dependency, found the CMake way (find_package / pkg-config).
# scripts/install-deps.sh installs all of them from Debian.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Torch REQUIRED)
find_package(NLopt REQUIRED)
find_package(ompl REQUIRED CONFIG PATHS /usr/share/ompl/cmake)  # no imported target: OMPL_INCLUDE_DIRS / OMPL_LIBRARIES
find_package(mujoco 2.2 REQUIRED)    # its CMake config needs libqhull-dev (scripts/install-deps.sh)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(CycloneDDS 0.10 REQUIRED CONFIG)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# Torch's CMake config adds flags we do not want project-wide; keep it on its targets only.
add_library(stamo_torch INTERFACE)
target_link_libraries(stamo_torch INTERFACE ${TORCH_LIBRARIES})
target_include_directories(stamo_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})

add_library(stamo_ompl INTERFACE)
target_include_directories(stamo_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
target_link_libraries(stamo_ompl INTERFACE ${OMPL_LIBRARIES})

add_library(stamo_hdf5 INTERFACE)
target_include_directories(stamo_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_link_libraries(stamo_hdf5 INTERFACE ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
target_compile_definitions(stamo_hdf5 INTERFACE ${HDF5_DEFINITIONS})

# Public headers of the project and the two libraries every part's API uses.
add_library(stamo_headers INTERFACE)
target_include_directories(stamo_headers INTERFACE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(stamo_headers INTERFACE Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs)
