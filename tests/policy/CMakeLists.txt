# The policy library's rules, options and state, on hand-made network outputs:
# no model, no process.
embert_add_gtest(embert_policy_tests
  SOURCES class_words_test.cc options_test.cc outcome_memory_test.cc policy_test.cc
  LIBS embert_policy)
