# The Simulator service (sim/worker/service) in process; it renders.
if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_gtest(embert_worker_tests SOURCES service_test.cc serve_config_test.cc LIBS embert_sim_service embert_client)
target_include_directories(embert_worker_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_dependencies(embert_worker_tests embert_render_assets)
embert_add_python_test(embert_worker_python_client tests/worker/python_client_test.py)
embert_add_python_test(embert_worker_metrics tests/worker/metrics_test.py)
