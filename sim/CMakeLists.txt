# embert_sim: the headless household simulator with ALFRED semantics (DESIGN §4, §5).
# No gRPC here; the worker daemon in worker/ adapts it to the Simulator service.
add_library(embert_sim STATIC
  src/npy.cc
)
target_include_directories(embert_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_sim
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE nlohmann_json::nlohmann_json box2d::box2d SUNDIALS::cvode assimp::assimp
          ${OpenCV_LIBS})
embert_target_defaults(embert_sim)

add_subdirectory(worker)
