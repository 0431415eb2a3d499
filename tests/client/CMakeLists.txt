# Unit tests of the client's pure parts.
embert_add_gtest(embert_client_tests
  SOURCES retry_test.cc eval_report_test.cc eval_schema_test.cc eval_select_test.cc recording_test.cc
  LIBS embert_client absl::time)
