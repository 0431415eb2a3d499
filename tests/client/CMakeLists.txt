# Unit tests of the client's pure parts, and its command line against the real programs.
embert_add_gtest(embert_client_tests
  SOURCES retry_test.cc eval_report_test.cc eval_schema_test.cc eval_select_test.cc recording_test.cc
  LIBS embert_client absl::time)
embert_add_python_test(embert_cli tests/client/cli_test.py)
embert_add_python_test(embert_demo_procedural tests/client/demo_test.py)
