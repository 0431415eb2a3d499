# embert-sim datagen: the import's annotations, and shards of real renders
# read back and checked (that part renders).
embert_add_gtest(embert_datagen_annotations_tests SOURCES annotations_test.cc
                 LIBS embert_sim nlohmann_json::nlohmann_json)
# the shard writer and the manifest (embert_datagen), read back; no rendering
embert_add_gtest(embert_datagen_shard_tests SOURCES shard_test.cc LIBS embert_datagen embert_safetensors)
# which trajectories a run takes: train without the development split
embert_add_gtest(embert_datagen_selection_tests SOURCES selection_test.cc LIBS embert_datagen)
if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_python_test(embert_datagen_shards tests/datagen/datagen_test.py)
# embert dagger through a real embertd and embert-sim (the bundled model)
embert_add_python_test(embert_dagger_rollouts tests/datagen/dagger_test.py)
