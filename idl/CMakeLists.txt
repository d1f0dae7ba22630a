# DDS types, compiled once into a static library (idlc_generate's
# INTERFACE library would recompile the generated .c into every consumer).
idlc_generate(TARGET stamo_idl_gen FILES plan.idl WARNINGS no-implicit-extensibility)
add_library(stamo_idl STATIC)
target_link_libraries(stamo_idl PRIVATE stamo_idl_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(stamo_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
