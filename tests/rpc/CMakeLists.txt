# The rpc library both daemons share (proto/rpc): the log format, metrics and their HTTP endpoint.
embert_add_gtest(embert_rpc_tests
  SOURCES log_format_test.cc metrics_endpoint_test.cc metrics_test.cc task_name_test.cc
  LIBS embert_rpc absl::strings PkgConfig::CPPHTTPLIB)
embert_add_python_test(embert_daemon_logs tests/rpc/daemon_logs_test.py)
