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

# fuzz targets: seed corpus + deterministic mutations, must not crash
set(EMBERT_SIM_FUZZ_SEED_TRAJ
    "${EMBERT_ALFRED_DIR}/json_2.1.0/valid_seen/pick_heat_then_place_in_recep-Apple-None-DiningTable-26/trial_T20190907_060234_011675/traj_data.json")
foreach(fuzz mask_rle_fuzz traj_data_fuzz npy_fuzz)
  add_executable(${fuzz} ${fuzz}.cc)
  target_link_libraries(${fuzz} PRIVATE embert_sim)
  embert_target_defaults(${fuzz})
endforeach()
add_test(NAME sim.mask_rle_fuzz COMMAND mask_rle_fuzz)
add_test(NAME sim.traj_data_fuzz COMMAND traj_data_fuzz ${EMBERT_SIM_FUZZ_SEED_TRAJ})
add_test(NAME sim.npy_fuzz COMMAND npy_fuzz ${EMBERT_ALFRED_DIR}/layouts/FloorPlan1-layout.npy)

# speed of the core without rendering (a benchmark, not a test)
if(EMBERT_BUILD_BENCHMARKS)
  add_executable(embert_sim_benchmark sim_benchmark.cc)
  target_link_libraries(embert_sim_benchmark PRIVATE embert_sim benchmark::benchmark)
  target_compile_definitions(embert_sim_benchmark PRIVATE EMBERT_ALFRED_DIR="${EMBERT_ALFRED_DIR}")
  embert_target_defaults(embert_sim_benchmark)
endif()
