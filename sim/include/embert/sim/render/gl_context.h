// A headless OpenGL 3.3 core context through EGL, with no display and no
// window: rendering goes to framebuffer objects only.
#ifndef EMBERT_SIM_RENDER_GL_CONTEXT_H_
#define EMBERT_SIM_RENDER_GL_CONTEXT_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace embert::sim::render {

enum class EglPlatform {
  kAuto,         // the NVIDIA/hardware device platform if one works, else Mesa surfaceless
  kSurfaceless,  // EGL_PLATFORM_SURFACELESS_MESA (llvmpipe on machines without a GPU)
  kDevice,       // EGL_EXT_platform_device with a non-software device
};

// Parses "auto", "surfaceless" or "device".
absl::StatusOr<EglPlatform> ParseEglPlatform(const std::string& name);

// Owns an EGL display and context. Not thread-safe: the context is current on
// the thread that created it; use one GlContext per thread.
class GlContext {
 public:
  // Creates the context and makes it current. On failure the error lists
  // every platform tried and why it failed.
  static absl::StatusOr<std::unique_ptr<GlContext>> Create(EglPlatform platform);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Makes the context current on the calling thread.
  absl::Status MakeCurrent();

  // "surfaceless" or "device", and GL_RENDERER / GL_VERSION strings.
  const std::string& platform_name() const { return platform_name_; }
  const std::string& gl_renderer() const { return gl_renderer_; }
  const std::string& gl_version() const { return gl_version_; }

 private:
  GlContext() = default;
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  std::string platform_name_, gl_renderer_, gl_version_;
};

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_GL_CONTEXT_H_
