embert_add_gtest(embert_sim_tests
  SOURCES npy_test.cc mask_test.cc object_class_test.cc
  LIBS embert_sim)

# expert replay of ALFRED valid_seen (the dataset copy of scripts/setup)
embert_add_gtest(embert_sim_alfred_tests
  SOURCES alfred_replay_test.cc
  LIBS embert_sim)

# fuzz targets: seed corpus + deterministic mutations, must not crash
foreach(fuzz mask_rle_fuzz)
  add_executable(${fuzz} ${fuzz}.cc)
  target_link_libraries(${fuzz} PRIVATE embert_sim)
  embert_target_defaults(${fuzz})
  add_test(NAME sim.${fuzz} COMMAND ${fuzz})
endforeach()
