embert_add_gtest(embert_model_tests
  SOURCES config_test.cc
  LIBS embert_model)
