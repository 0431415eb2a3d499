# The rpc library both daemons share (proto/rpc): metrics and their HTTP endpoint.
embert_add_gtest(embert_rpc_tests
  SOURCES metrics_endpoint_test.cc metrics_test.cc
  LIBS embert_rpc absl::strings PkgConfig::CPPHTTPLIB)
