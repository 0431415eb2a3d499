# unit tests of the simulator core, on a small hand-built scene
add_library(embert_sim_test_scene STATIC test_scene.cc)
target_link_libraries(embert_sim_test_scene PUBLIC embert_sim)
embert_target_defaults(embert_sim_test_scene)

embert_add_gtest(embert_sim_tests
  SOURCES npy_test.cc mask_test.cc object_class_test.cc actions_test.cc dynamics_test.cc
          task_test.cc determinism_test.cc alfred_test.cc
  LIBS embert_sim embert_sim_test_scene absl::str_format)

# prints the world hash of the scripted run, for the cross-process determinism test
add_executable(sim_world_hash sim_world_hash.cc)
target_link_libraries(sim_world_hash PRIVATE embert_sim_test_scene)
embert_target_defaults(sim_world_hash)
add_dependencies(embert_sim_tests sim_world_hash)

# counts allocations with its own global operator new
embert_add_gtest(embert_sim_alloc_tests
  SOURCES alloc_test.cc
  LIBS embert_sim embert_sim_test_scene)

# expert replay of ALFRED valid_seen (the dataset copy of scripts/setup)
embert_add_gtest(embert_sim_alfred_tests
  SOURCES alfred_replay_test.cc corrective_expert_test.cc
  LIBS embert_sim)

# speed of the core without rendering (a benchmark, not a test)
if(EMBERT_BUILD_BENCHMARKS)
  add_executable(embert_sim_benchmark sim_benchmark.cc)
  target_link_libraries(embert_sim_benchmark PRIVATE embert_sim benchmark::benchmark)
  target_compile_definitions(embert_sim_benchmark PRIVATE EMBERT_ALFRED_DIR="${EMBERT_ALFRED_DIR}")
  embert_target_defaults(embert_sim_benchmark)
endif()
