if(NOT EMBERT_WITH_RENDERING)
  return()
endif()
# the ALFRED checks, shared by the ctest subset and the full-figure tool
add_library(embert_render_checks STATIC alfred_checks.cc)
target_link_libraries(embert_render_checks PUBLIC embert_sim)
embert_target_defaults(embert_render_checks)

embert_add_gtest(embert_render_tests
  SOURCES asset_library_test.cc renderer_test.cc perception_test.cc world_scene_test.cc panorama_cache_test.cc
          alfred_checks_test.cc
  LIBS embert_render_checks embert_sim)
add_dependencies(embert_render_tests embert_render_assets)

add_executable(embert-render-checks render_checks_main.cc)
target_link_libraries(embert-render-checks PRIVATE embert_render_checks)
embert_target_defaults(embert-render-checks)

if(EMBERT_BUILD_BENCHMARKS)
  add_executable(embert_render_benchmark render_benchmark.cc)
  target_link_libraries(embert_render_benchmark PRIVATE embert_sim benchmark::benchmark)
  embert_target_defaults(embert_render_benchmark)
  add_dependencies(embert_render_benchmark embert_render_assets)
endif()

# embert-sim render on an ALFRED path and on generated/<split>/<seed>
embert_add_python_test(embert_render_command tests/render/render_command_test.py)
