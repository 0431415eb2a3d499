#include "embert/sim/render/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <cstring>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace embert::sim::render {
namespace {

std::string EglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return absl::StrCat("0x", absl::Hex(code));
  }
}

bool HasExtension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

// initialises `dpy` and creates a current 3.3 core context on it
absl::StatusOr<EGLContext> InitContext(EGLDisplay dpy) {
  EGLint major = 0, minor = 0;
  if (!eglInitialize(dpy, &major, &minor)) {
    return absl::UnavailableError(absl::StrCat("eglInitialize: ", EglErrorName(eglGetError())));
  }
  // we render to FBOs only; surfaceless displays offer pbuffer configs only
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                   EGL_NONE};
  EGLConfig config = nullptr;
  EGLint num_configs = 0;
  if (!eglChooseConfig(dpy, config_attribs, &config, 1, &num_configs) || num_configs < 1) {
    const char* ext = eglQueryString(dpy, EGL_EXTENSIONS);
    if (!HasExtension(ext, "EGL_KHR_no_config_context")) {
      eglTerminate(dpy);
      return absl::UnavailableError("eglChooseConfig: no pbuffer config with EGL_OPENGL_BIT");
    }
    config = EGL_NO_CONFIG_KHR;
  }
  if (!eglBindAPI(EGL_OPENGL_API)) {
    eglTerminate(dpy);
    return absl::UnavailableError("eglBindAPI(EGL_OPENGL_API) failed");
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                3,
                                EGL_CONTEXT_MINOR_VERSION,
                                3,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT) {
    const EGLint err = eglGetError();
    eglTerminate(dpy);
    return absl::UnavailableError(absl::StrCat("eglCreateContext(OpenGL 3.3 core): ", EglErrorName(err)));
  }
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    const EGLint err = eglGetError();
    eglDestroyContext(dpy, ctx);
    eglTerminate(dpy);
    return absl::UnavailableError(absl::StrCat("eglMakeCurrent: ", EglErrorName(err)));
  }
  return ctx;
}

struct Attempt {
  EGLDisplay dpy = EGL_NO_DISPLAY;
  EGLContext ctx = EGL_NO_CONTEXT;
};

absl::StatusOr<Attempt> TrySurfaceless() {
  auto get_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_display == nullptr) return absl::UnavailableError("no eglGetPlatformDisplayEXT");
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client_ext, "EGL_MESA_platform_surfaceless")) {
    return absl::UnavailableError("EGL_MESA_platform_surfaceless not offered (Mesa missing?)");
  }
  EGLDisplay dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (dpy == EGL_NO_DISPLAY) {
    return absl::UnavailableError(
        absl::StrCat("eglGetPlatformDisplayEXT(surfaceless): ", EglErrorName(eglGetError())));
  }
  absl::StatusOr<EGLContext> ctx = InitContext(dpy);
  if (!ctx.ok()) return ctx.status();
  return Attempt{dpy, *ctx};
}

absl::StatusOr<Attempt> TryDevice() {
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client_ext, "EGL_EXT_platform_device")) {
    return absl::UnavailableError("EGL_EXT_platform_device not offered");
  }
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_string =
      reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  auto get_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (query_devices == nullptr || query_string == nullptr || get_display == nullptr) {
    return absl::UnavailableError("device enumeration entry points missing");
  }
  EGLDeviceEXT devices[16];
  EGLint count = 0;
  if (!query_devices(16, devices, &count) || count == 0) {
    return absl::UnavailableError("eglQueryDevicesEXT found no device");
  }
  std::vector<std::string> why;
  for (EGLint i = 0; i < count; ++i) {
    // mesa's software device is the surfaceless path in disguise: skip it
    const char* dev_ext = query_string(devices[i], EGL_EXTENSIONS);
    if (HasExtension(dev_ext, "EGL_MESA_device_software")) {
      why.push_back(absl::StrCat("device ", i, ": software"));
      continue;
    }
    EGLDisplay dpy = get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
    if (dpy == EGL_NO_DISPLAY) {
      why.push_back(absl::StrCat("device ", i, ": no display"));
      continue;
    }
    absl::StatusOr<EGLContext> ctx = InitContext(dpy);
    if (ctx.ok()) return Attempt{dpy, *ctx};
    why.push_back(absl::StrCat("device ", i, ": ", ctx.status().message()));
  }
  return absl::UnavailableError(absl::StrCat("no hardware EGL device: ", absl::StrJoin(why, "; ")));
}

}  // namespace

absl::StatusOr<EglPlatform> ParseEglPlatform(const std::string& name) {
  if (name == "auto") return EglPlatform::kAuto;
  if (name == "surfaceless") return EglPlatform::kSurfaceless;
  if (name == "device") return EglPlatform::kDevice;
  return absl::InvalidArgumentError(
      absl::StrCat("egl platform '", name, "': expected auto, surfaceless or device"));
}

absl::StatusOr<std::unique_ptr<GlContext>> GlContext::Create(EglPlatform platform) {
  std::vector<std::string> failures;
  absl::StatusOr<Attempt> attempt = absl::UnavailableError("not tried");
  std::string name;
  if (platform == EglPlatform::kDevice || platform == EglPlatform::kAuto) {
    attempt = TryDevice();
    name = "device";
    if (!attempt.ok()) failures.push_back(absl::StrCat("device: ", attempt.status().message()));
  }
  if (!attempt.ok() && (platform == EglPlatform::kSurfaceless || platform == EglPlatform::kAuto)) {
    attempt = TrySurfaceless();
    name = "surfaceless";
    if (!attempt.ok()) {
      failures.push_back(absl::StrCat("surfaceless: ", attempt.status().message()));
    }
  }
  if (!attempt.ok()) {
    return absl::UnavailableError(
        absl::StrCat("no headless OpenGL 3.3 context (install Mesa's libegl-mesa0 for llvmpipe, or the "
                     "NVIDIA EGL driver): ",
                     absl::StrJoin(failures, " | ")));
  }
  std::unique_ptr<GlContext> gl(new GlContext());
  gl->display_ = attempt->dpy;
  gl->context_ = attempt->ctx;
  gl->platform_name_ = name;
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  gl->gl_renderer_ = renderer != nullptr ? renderer : "?";
  gl->gl_version_ = version != nullptr ? version : "?";
  return gl;
}

GlContext::~GlContext() {
  auto dpy = static_cast<EGLDisplay>(display_);
  if (dpy == EGL_NO_DISPLAY) return;
  eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  // no eglTerminate: the display is shared by every context of the process
  if (context_ != nullptr) eglDestroyContext(dpy, static_cast<EGLContext>(context_));
}

absl::Status GlContext::MakeCurrent() {
  if (!eglMakeCurrent(static_cast<EGLDisplay>(display_), EGL_NO_SURFACE, EGL_NO_SURFACE,
                      static_cast<EGLContext>(context_))) {
    return absl::InternalError(absl::StrCat("eglMakeCurrent: ", EglErrorName(eglGetError())));
  }
  return absl::OkStatus();
}

}  // namespace embert::sim::render
