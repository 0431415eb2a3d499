# Unit tests of embertd's parts, and integration tests that run the real
# embertd binary (built first) against an in-process model.
embert_add_gtest(embert_server_tests
  SOURCES auth_test.cc bench_server_test.cc call_gate_test.cc config_test.cc convert_test.cc embertd_process.cc embertd_test.cc memory_return_test.cc
          periodic_thread_test.cc quoted_value_test.cc session_registry_test.cc session_store_test.cc socket_buffers_test.cc
          stats_test.cc step_batcher_test.cc validate_test.cc
  LIBS embert_server embert_client)
target_include_directories(embert_server_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(embert_server_tests embertd)

embert_add_python_test(embert_server_python_client tests/server/python_client_test.py)
embert_add_python_test(embert_server_metrics tests/server/metrics_test.py)
