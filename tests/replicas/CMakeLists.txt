# Replicas behind a balancer (docs/operations.md, "Replicas"): the x-embert-session
# metadata embertd checks, three embertd behind the real HAProxy, the Kubernetes
# manifests against the API models, and an evaluation in shards merged.
embert_add_gtest(embert_replicas_tests
  SOURCES session_key_test.cc replicas_test.cc ${PROJECT_SOURCE_DIR}/tests/server/embertd_process.cc
  LIBS embert_client embert_proto absl::strings absl::time)
target_include_directories(embert_replicas_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(embert_replicas_tests embertd)

embert_add_python_test(embert_k8s_manifests tests/replicas/k8s_manifests_test.py)

# the shards of an evaluation merged (embert-sim renders)
if(EMBERT_WITH_RENDERING)
  embert_add_python_test(embert_eval_shards tests/replicas/eval_shard_test.py)
  set_tests_properties(embert_eval_shards PROPERTIES TIMEOUT 300)
endif()
