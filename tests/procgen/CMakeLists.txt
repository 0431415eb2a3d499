embert_add_gtest(embert_procgen_tests
  SOURCES room_test.cc scene_generator_test.cc navigation_test.cc generate_test.cc language_test.cc
  LIBS embert_sim)

# determinism across processes: two runs of `embert-sim generate` write identical files
if(TARGET embert-sim)
  add_test(NAME procgen.generate_across_processes
           COMMAND ${CMAKE_COMMAND} -DSIM=$<TARGET_FILE:embert-sim> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generate_runs
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/generate_twice.cmake)
endif()

# speed of generation and of replaying generated experts (a benchmark, not a test)
if(EMBERT_BUILD_BENCHMARKS)
  add_executable(embert_procgen_benchmark procgen_benchmark.cc)
  target_link_libraries(embert_procgen_benchmark PRIVATE embert_sim benchmark::benchmark)
  embert_target_defaults(embert_procgen_benchmark)
endif()
