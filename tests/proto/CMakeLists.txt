embert_add_gtest(embert_proto_tests
  SOURCES common_proto_test.cc
  LIBS embert_proto)
