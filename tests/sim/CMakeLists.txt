embert_add_gtest(embert_sim_tests
  SOURCES npy_test.cc
  LIBS embert_sim)
