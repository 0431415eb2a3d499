# embert_policy: the agent's policy (rules over the network's choices, the
# presets, the per-session state). Depends on embert_model only: no gRPC, no
# proto, no simulator.
add_library(embert_policy STATIC
  src/class_words.cc
  src/failure.cc
  src/options.cc
  src/outcome_memory.cc
  src/policy.cc
  src/rules.cc
  src/state.cc
)
target_include_directories(embert_policy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_policy
  PUBLIC embert_model absl::status absl::statusor absl::strings absl::flat_hash_map absl::flat_hash_set)
embert_target_defaults(embert_policy)
