# Each part owns one folder below; folders are added once they exist.
foreach(dir unit/common unit/sim unit/data unit/latent unit/planner unit/eval unit/service integration comparison)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(STAMO_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# scripts/compare-parts.sh (the resumable long comparison) with a stand-in stamo: no bundles needed.
add_test(NAME CompareParts.ReusesExistingPartsAndRunsOnlyTheMissingEpisodes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_parts_test.sh $<TARGET_FILE:stamo>)
set_tests_properties(CompareParts.ReusesExistingPartsAndRunsOnlyTheMissingEpisodes PROPERTIES LABELS unit TIMEOUT 120)

# Layering (docs/architecture.md): the StaMo planner links nothing of the DINO-WM baseline or of
# stamo_eval. At configure time, over the planner's link closure; after the build, over the symbols
# of its archives.
function(stamo_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t} OR t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(deps ${t} INTERFACE_LINK_LIBRARIES)
    get_target_property(direct ${t} LINK_LIBRARIES)
    foreach(d IN LISTS deps direct)
      if(d AND NOT d MATCHES "-NOTFOUND$")
        string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" d "${d}")
        list(APPEND todo ${d})
      endif()
    endforeach()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()
stamo_link_closure(stamo_planner planner_closure)
foreach(forbidden stamo_dinowm stamo_eval)
  if(forbidden IN_LIST planner_closure)
    message(FATAL_ERROR "stamo_planner links ${forbidden} (closure: ${planner_closure}); "
                        "the planner must link nothing of the baseline or the evaluation layer")
  endif()
endforeach()
add_test(NAME Layers.PlannerLinksNothingOfTheDinoWmBaseline
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/layering_test.sh $<TARGET_FILE:stamo_dinowm>
                 $<TARGET_FILE:stamo_models> $<TARGET_FILE:stamo_path> $<TARGET_FILE:stamo_optimize>
                 $<TARGET_FILE:stamo_planner>)
set_tests_properties(Layers.PlannerLinksNothingOfTheDinoWmBaseline PROPERTIES LABELS "unit;planner;dinowm" TIMEOUT 60)

# docs/results.md and the README: every table marked `<!-- generated: stamo report ... -->` is what
# `stamo report` prints from the reports in results/ (regenerate with `stamo report docs FILE...`).
add_test(NAME Docs.GeneratedTablesMatchTheReportsInResults
         COMMAND $<TARGET_FILE:stamo> report docs README.md docs/results.md --check
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(Docs.GeneratedTablesMatchTheReportsInResults PROPERTIES LABELS "unit;docs" TIMEOUT 120)
# docs/cli.md is every command's --help as the program prints it (regenerate with scripts/cli-reference.py).
add_test(NAME Docs.CliReferenceIsEveryCommandsHelpAsTheProgramPrintsIt
         COMMAND python3 ${PROJECT_SOURCE_DIR}/scripts/cli-reference.py $<TARGET_FILE:stamo> --check
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(Docs.CliReferenceIsEveryCommandsHelpAsTheProgramPrintsIt PROPERTIES LABELS "unit;docs" TIMEOUT 120)
