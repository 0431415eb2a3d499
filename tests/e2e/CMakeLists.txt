# End-to-end tests: embertd and embert-sim as real processes on Unix sockets,
# driven by the embert binary; they need the renderer.
if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_gtest(embert_e2e_tests
  SOURCES e2e_test.cc daemon.cc json_schema.cc
  LIBS embert_render_checks embert_sim nlohmann_json::nlohmann_json absl::strings absl::time
       ${OpenCV_LIBS})
target_include_directories(embert_e2e_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(embert_e2e_tests embertd embert-sim embert embert_render_assets)

# TLS, mutual TLS, tokens and tenants across both daemons and the embert binary
embert_add_gtest(embert_security_tests
  SOURCES security_test.cc daemon.cc
  LIBS embert_client embert_proto absl::strings absl::time)
add_dependencies(embert_security_tests embertd embert-sim embert)

# kill -9 of both daemons in the middle of an evaluation: every episode as if nothing happened
embert_add_gtest(embert_durability_tests
  SOURCES durability_test.cc daemon.cc
  LIBS nlohmann_json::nlohmann_json absl::status absl::statusor absl::strings absl::time)
add_dependencies(embert_durability_tests embertd embert-sim embert)
