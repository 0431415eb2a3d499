// The headless renderer: one OpenGL pass into an FBO with two colour targets,
// RGB with simple lighting and the 32-bit instance handle of every pixel.
#ifndef EMBERT_SIM_RENDER_RENDERER_H_
#define EMBERT_SIM_RENDER_RENDERER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/sim/mask.h"
#include "embert/sim/render/gl_context.h"
#include "embert/sim/render/render_scene.h"

namespace embert::sim::render {

struct RendererOptions {
  EglPlatform platform = EglPlatform::kAuto;
  std::string asset_dir;  // empty: DefaultAssetDir()
  int width = kFrameWidth;
  int height = kFrameHeight;

  // InvalidArgument naming the field when a size is outside [16, 4096].
  absl::Status Validate() const;
};

// One rendered frame, rows top to bottom.
struct RenderedView {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // [height, width, 3]
  InstanceMap instances;     // [height, width] handles, 0 = none
};

// Owns a GL context, the class meshes on the GPU and the framebuffer. Not
// thread-safe; one Renderer per thread.
class Renderer {
 public:
  // Loads the asset library and creates the context; the error says which
  // step failed (no EGL platform, missing assets, shader compile log).
  static absl::StatusOr<std::unique_ptr<Renderer>> Create(const RendererOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Draws `scene` from `camera` into *view, reusing its buffers. Invisible
  // instances are skipped. InvalidArgument if an instance names a class with
  // no mesh; the view is then left unchanged.
  absl::Status Render(const RenderScene& scene, const CameraPose& camera, RenderedView* view);

  int width() const;
  int height() const;
  const GlContext& context() const;

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_RENDERER_H_
