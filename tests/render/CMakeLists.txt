if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
embert_add_gtest(embert_render_tests
  SOURCES asset_library_test.cc renderer_test.cc perception_test.cc world_scene_test.cc
  LIBS embert_sim)
add_dependencies(embert_render_tests embert_render_assets)
