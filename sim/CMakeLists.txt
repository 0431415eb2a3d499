# embert_sim: the headless household simulator with ALFRED semantics (DESIGN §4, §5).
# No gRPC here; the worker daemon in worker/ adapts it to the Simulator service.
# Core sources are src/*.cc, procedural generation src/procgen/*.cc; rendering and perception add theirs in src/render/render.cmake.
file(GLOB EMBERT_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/src/procgen/*.cc)
add_library(embert_sim STATIC ${EMBERT_SIM_SOURCES})
target_include_directories(embert_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_sim
  PUBLIC absl::status absl::statusor absl::strings absl::function_ref absl::synchronization
  PRIVATE nlohmann_json::nlohmann_json box2d::box2d SUNDIALS::cvode)
embert_target_defaults(embert_sim)
# the ALFRED root that DefaultAlfredRoot() returns when EMBERT_ALFRED_DIR is unset
target_compile_definitions(embert_sim PRIVATE EMBERT_DEFAULT_ALFRED_DIR="${EMBERT_ALFRED_DIR}")

if(EMBERT_WITH_RENDERING)
  include(${CMAKE_CURRENT_SOURCE_DIR}/src/render/render.cmake OPTIONAL)
endif()

add_subdirectory(worker)
