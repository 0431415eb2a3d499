# Rendering and perception (DESIGN §5), added to embert_sim when
# EMBERT_WITH_RENDERING is ON: assimp assets, the EGL renderer, panoramas and
# OpenCV perception.
set(EMBERT_RENDER_DIR ${CMAKE_CURRENT_LIST_DIR})
set(EMBERT_RENDER_ASSET_DIR ${CMAKE_BINARY_DIR}/assets CACHE INTERNAL "generated class meshes")
file(GLOB EMBERT_RENDER_SOURCES CONFIGURE_DEPENDS ${EMBERT_RENDER_DIR}/*.cc)
list(REMOVE_ITEM EMBERT_RENDER_SOURCES ${EMBERT_RENDER_DIR}/asset_generator_main.cc)
target_sources(embert_sim PRIVATE ${EMBERT_RENDER_SOURCES})
target_link_libraries(embert_sim PRIVATE OpenGL::OpenGL OpenGL::EGL assimp::assimp ${OpenCV_LIBS})
target_include_directories(embert_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(embert_sim PUBLIC EMBERT_WITH_RENDERING=1
                           PRIVATE EMBERT_RENDER_ASSET_DIR="${EMBERT_RENDER_ASSET_DIR}")

# the class meshes, generated at build time into the build tree
add_executable(embert-render-assets ${EMBERT_RENDER_DIR}/asset_generator_main.cc)
target_link_libraries(embert-render-assets PRIVATE embert_sim)
embert_target_defaults(embert-render-assets)
add_custom_command(
  OUTPUT ${EMBERT_RENDER_ASSET_DIR}/manifest.txt
  COMMAND embert-render-assets ${EMBERT_RENDER_ASSET_DIR}
  DEPENDS embert-render-assets
  COMMENT "Generating class meshes (glTF 2) in ${EMBERT_RENDER_ASSET_DIR}"
  VERBATIM)
add_custom_target(embert_render_assets ALL DEPENDS ${EMBERT_RENDER_ASSET_DIR}/manifest.txt)

# HOG lives in objdetect, which the project-wide find_package does not ask for
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs objdetect)
target_link_libraries(embert_sim PRIVATE ${OpenCV_LIBS})
