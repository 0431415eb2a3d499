# The rpc library both daemons share (rpc/): the idle registry, the server runner, the log format,
# task names, metrics and their HTTP endpoint.
embert_add_gtest(embert_rpc_tests
  SOURCES daemon_server_test.cc idle_registry_test.cc log_format_test.cc metrics_endpoint_test.cc metrics_test.cc
          run_main_test.cc task_name_test.cc
  LIBS embert_rpc embert_proto absl::strings CLI11::CLI11 PkgConfig::CPPHTTPLIB)
embert_add_python_test(embert_daemon_logs tests/rpc/daemon_logs_test.py)
