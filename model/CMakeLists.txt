# embert_model: the EmBERT network in Eigen (DESIGN §3). No gRPC here.
add_library(embert_model STATIC
  src/config.cc
)
target_include_directories(embert_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_model
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen OpenMP::OpenMP_CXX)
embert_target_defaults(embert_model)
