# embert_datagen: the training shard format "embert-datagen-1" (docs/training.md): the
# trajectory record, the shard writer and the manifest, shared by `embert-sim datagen` (the
# expert's trajectories) and `embert dagger` (rollouts through embertd and embert-sim).
# It renders nothing; embert_sim gives it the action and class names, embert_safetensors the file
# and the half floats the records hold.
file(GLOB EMBERT_DATAGEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(embert_datagen STATIC ${EMBERT_DATAGEN_SOURCES})
target_include_directories(embert_datagen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_datagen
  PUBLIC embert_sim embert_safetensors absl::status absl::statusor absl::strings absl::synchronization
         nlohmann_json::nlohmann_json Threads::Threads)
embert_target_defaults(embert_datagen)
