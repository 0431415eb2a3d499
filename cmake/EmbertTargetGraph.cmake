# Writes ${CMAKE_BINARY_DIR}/target_graph.txt: one line per library or
# program defined outside tests/, "TARGET: DEP DEP ...", listing the project
# libraries it links directly (PUBLIC and PRIVATE; interface targets, which
# carry flags only, left out). docs/architecture.md's table is checked
# against it (tests/docs).

# the targets of `dir` and its subdirectories, tests/ left out
function(embert_collect_targets dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    if(NOT sub MATCHES "/tests$")
      embert_collect_targets(${sub} more)
      list(APPEND targets ${more})
    endif()
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()

function(embert_write_target_graph)
  embert_collect_targets(${PROJECT_SOURCE_DIR} targets)
  set(text "")
  foreach(t ${targets})
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "UTILITY" OR type STREQUAL "INTERFACE_LIBRARY")
      continue()
    endif()
    get_target_property(libs ${t} LINK_LIBRARIES)
    set(deps "")
    foreach(lib ${libs})
      if(lib IN_LIST targets)
        get_target_property(lib_type ${lib} TYPE)
        if(NOT lib_type STREQUAL "INTERFACE_LIBRARY")
          list(APPEND deps ${lib})
        endif()
      endif()
    endforeach()
    list(REMOVE_DUPLICATES deps)
    list(SORT deps)
    list(JOIN deps " " line)
    string(APPEND text "${t}: ${line}\n")
  endforeach()
  file(WRITE ${CMAKE_BINARY_DIR}/target_graph.txt "${text}")
endfunction()
