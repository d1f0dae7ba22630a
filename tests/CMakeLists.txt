# Each part owns one folder below; folders are added once they exist.
foreach(dir unit/common unit/sim unit/data unit/latent unit/planner unit/service integration comparison)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(STAMO_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# scripts/compare-parts.sh (the resumable long comparison) with a stand-in stamo: no bundles needed.
add_test(NAME CompareParts.ReusesExistingPartsAndRunsOnlyTheMissingEpisodes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_parts_test.sh)
set_tests_properties(CompareParts.ReusesExistingPartsAndRunsOnlyTheMissingEpisodes PROPERTIES LABELS unit TIMEOUT 120)
