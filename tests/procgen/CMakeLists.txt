embert_add_gtest(embert_procgen_tests
  SOURCES room_test.cc scene_generator_test.cc navigation_test.cc generate_test.cc language_test.cc
  LIBS embert_sim)
