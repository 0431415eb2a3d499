embert_add_gtest(embert_panorama_tests
  SOURCES panorama_test.cc
  LIBS embert_panorama embert_client)
