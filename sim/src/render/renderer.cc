#include "embert/sim/render/renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "embert/sim/render/asset_library.h"
#include "embert/sim/render/camera.h"

namespace embert::sim::render {
namespace {

constexpr const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_color;
uniform mat4 u_mvp;
uniform mat3 u_normal;
out vec3 v_color;
void main() {
  vec3 n = normalize(u_normal * a_normal);
  // key light from above and a weaker fill from the side: faces stay distinct
  float key = max(dot(n, normalize(vec3(0.3, 1.0, 0.45))), 0.0);
  float fill = max(dot(n, normalize(vec3(-0.6, 0.2, -0.7))), 0.0);
  v_color = a_color * (0.42 + 0.45 * key + 0.18 * fill);
  gl_Position = u_mvp * vec4(a_pos, 1.0);
}
)";

constexpr const char* kFragmentShader = R"(#version 330 core
in vec3 v_color;
uniform uint u_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
void main() {
  o_color = vec4(min(v_color, vec3(1.0)), 1.0);
  o_id = u_id;
}
)";

// a run of indices that moves as one with the instance's open fraction
struct Segment {
  PartMotion motion = PartMotion::kFixed;
  GLsizei count = 0;
  size_t first_index = 0;
  GLint base_vertex = 0;
  Vec3f lo{}, hi{};  // bounds in the unit cube, for hinge and slide placement
};

struct GpuClass {
  std::vector<Segment> segments;
};

absl::StatusOr<GLuint> CompileShader(GLenum type, const char* source) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof(log), nullptr, log);
    glDeleteShader(s);
    return absl::InternalError(absl::StrCat("shader compile: ", log));
  }
  return s;
}

// the part's motion about its own hinge, in metric local coordinates
Mat4 MotionMatrix(const Segment& seg, const RenderInstance& inst) {
  const float f = std::clamp(inst.open_fraction, 0.0f, 1.0f);
  if (seg.motion == PartMotion::kFixed || f == 0.0f) return Mat4{};
  const Vec3f& e = inst.extents;
  if (seg.motion == PartMotion::kHingeLeft) {
    const Vec3f hinge = {seg.lo[0] * e[0], 0, seg.hi[2] * e[2]};
    return Translation(hinge) * RotationY(-90.0f * f) * Translation({-hinge[0], -hinge[1], -hinge[2]});
  }
  if (seg.motion == PartMotion::kSlideFront) {
    return Translation({0, 0, 0.7f * f * (seg.hi[2] - seg.lo[2]) * e[2]});
  }
  const Vec3f hinge = {0, seg.lo[1] * e[1], seg.lo[2] * e[2]};
  return Translation(hinge) * RotationX(-100.0f * f) * Translation({-hinge[0], -hinge[1], -hinge[2]});
}

// inverse transpose of the upper 3x3, for normals under non-uniform scale
std::array<float, 9> NormalMatrix(const Mat4& m) {
  const float a = m.m[0], b = m.m[4], c = m.m[8];
  const float d = m.m[1], e = m.m[5], f = m.m[9];
  const float g = m.m[2], h = m.m[6], i = m.m[10];
  const float det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  const float inv = std::fabs(det) > 1e-12f ? 1.0f / det : 0.0f;
  // cofactor matrix / det, stored column-major
  return {(e * i - f * h) * inv, (c * h - b * i) * inv, (b * f - c * e) * inv,
          (f * g - d * i) * inv, (a * i - c * g) * inv, (c * d - a * f) * inv,
          (d * h - e * g) * inv, (b * g - a * h) * inv, (a * e - b * d) * inv};
}

// true when the instance's bounding sphere lies outside the view frustum;
// `tan_half` and `tan_half_y` are the tangents of the half fields of view
bool OutsideFrustum(const RenderInstance& inst, const Mat4& view_m, float tan_half, float tan_half_y) {
  const Vec3f c = view_m.TransformPoint(inst.center);
  const float ex = inst.extents[0], ey = inst.extents[1], ez = inst.extents[2];
  const float radius =
      0.5f * std::sqrt(ex * ex + ey * ey + ez * ez) * (inst.open_fraction > 0 ? 2.0f : 1.15f);
  const float depth = -c[2];
  const float kx = 1.0f / std::sqrt(1.0f + tan_half * tan_half);
  const float ky = 1.0f / std::sqrt(1.0f + tan_half_y * tan_half_y);
  if (depth + radius < kNearPlane) return true;
  if ((std::fabs(c[0]) - tan_half * depth) * kx > radius) return true;
  if ((std::fabs(c[1]) - tan_half_y * depth) * ky > radius) return true;
  return false;
}

}  // namespace

struct Renderer::Impl {
  std::unique_ptr<GlContext> gl;
  int width = 0, height = 0;
  GLuint program = 0, vao = 0, vbo = 0, ebo = 0;
  GLuint fbo = 0, color_rb = 0, id_rb = 0, depth_rb = 0;
  GLint u_mvp = -1, u_normal = -1, u_id = -1;
  std::unordered_map<std::string, GpuClass> classes;
  std::vector<uint8_t> rgba;              // readback scratch [h, w, 4]
  std::vector<const GpuClass*> resolved;  // per instance of the current scene

  absl::Status Init(const RendererOptions& options);
  absl::Status Upload(const AssetLibrary& library);
  // every visible instance's class into `resolved`; an unknown class is an error
  absl::Status Resolve(const RenderScene& scene);
  // both targets cleared: sky colour, handle 0, far depth
  void Clear();
  // one instance's segments, each moved by its part's motion
  void Draw(const RenderInstance& inst, const GpuClass& gpu, const CameraPose& camera, const Mat4& vp);
  // both targets into *view; rows come out top first (see ProjectionMatrix)
  void ReadBack(RenderedView* view);
  ~Impl() {
    if (gl == nullptr) return;
    glDeleteFramebuffers(1, &fbo);
    GLuint rbs[] = {color_rb, id_rb, depth_rb};
    glDeleteRenderbuffers(3, rbs);
    GLuint bufs[] = {vbo, ebo};
    glDeleteBuffers(2, bufs);
    glDeleteVertexArrays(1, &vao);
    glDeleteProgram(program);
  }
};

absl::Status RendererOptions::Validate() const {
  if (width < 16 || width > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("width ", width, " outside [16, 4096]"));
  }
  if (height < 16 || height > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("height ", height, " outside [16, 4096]"));
  }
  return absl::OkStatus();
}

absl::Status Renderer::Impl::Upload(const AssetLibrary& library) {
  // interleaved [pos 3, normal 3, colour 3] per vertex
  std::vector<float> vertices;
  std::vector<uint32_t> indices;
  for (const auto& [name, mesh] : library.meshes()) {
    GpuClass gpu;
    for (PartMotion motion :
         {PartMotion::kFixed, PartMotion::kHingeLeft, PartMotion::kSlideFront, PartMotion::kHingeBack}) {
      Segment seg;
      seg.motion = motion;
      seg.first_index = indices.size();
      seg.base_vertex = static_cast<GLint>(vertices.size() / 9);
      seg.lo = {1e9f, 1e9f, 1e9f};
      seg.hi = {-1e9f, -1e9f, -1e9f};
      uint32_t local_base = 0;
      for (const MeshPart& part : mesh.parts) {
        if (part.motion != motion) continue;
        const size_t n = part.positions.size() / 3;
        for (size_t v = 0; v < n; ++v) {
          for (int k = 0; k < 3; ++k) {
            seg.lo[k] = std::min(seg.lo[k], part.positions[3 * v + k]);
            seg.hi[k] = std::max(seg.hi[k], part.positions[3 * v + k]);
          }
          vertices.insert(vertices.end(), part.positions.begin() + 3 * v, part.positions.begin() + 3 * v + 3);
          vertices.insert(vertices.end(), part.normals.begin() + 3 * v, part.normals.begin() + 3 * v + 3);
          vertices.insert(vertices.end(), part.color.begin(), part.color.end());
        }
        for (uint32_t i : part.indices) indices.push_back(i + local_base);
        local_base += static_cast<uint32_t>(n);
      }
      seg.count = static_cast<GLsizei>(indices.size() - seg.first_index);
      if (seg.count > 0) gpu.segments.push_back(seg);
    }
    classes[name] = std::move(gpu);
  }
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &vbo);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)), vertices.data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * 4), indices.data(),
               GL_STATIC_DRAW);
  const GLsizei stride = 9 * sizeof(float);
  for (GLuint a = 0; a < 3; ++a) {
    glEnableVertexAttribArray(a);
    glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(static_cast<uintptr_t>(a * 3 * 4)));
  }
  return absl::OkStatus();
}

absl::Status Renderer::Impl::Init(const RendererOptions& options) {
  width = options.width;
  height = options.height;
  const std::string dir = options.asset_dir.empty() ? DefaultAssetDir() : options.asset_dir;
  absl::StatusOr<AssetLibrary> library = AssetLibrary::Load(dir);
  if (!library.ok()) return library.status();
  absl::StatusOr<std::unique_ptr<GlContext>> ctx = GlContext::Create(options.platform);
  if (!ctx.ok()) return ctx.status();
  gl = std::move(*ctx);

  absl::StatusOr<GLuint> vs = CompileShader(GL_VERTEX_SHADER, kVertexShader);
  if (!vs.ok()) return vs.status();
  absl::StatusOr<GLuint> fs = CompileShader(GL_FRAGMENT_SHADER, kFragmentShader);
  if (!fs.ok()) return fs.status();
  program = glCreateProgram();
  glAttachShader(program, *vs);
  glAttachShader(program, *fs);
  glLinkProgram(program);
  glDeleteShader(*vs);
  glDeleteShader(*fs);
  GLint linked = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &linked);
  if (!linked) {
    char log[2048];
    glGetProgramInfoLog(program, sizeof(log), nullptr, log);
    return absl::InternalError(absl::StrCat("shader link: ", log));
  }
  u_mvp = glGetUniformLocation(program, "u_mvp");
  u_normal = glGetUniformLocation(program, "u_normal");
  u_id = glGetUniformLocation(program, "u_id");

  absl::Status s = Upload(*library);
  if (!s.ok()) return s;

  // the two colour targets and depth
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  GLuint rbs[3];
  glGenRenderbuffers(3, rbs);
  color_rb = rbs[0];
  id_rb = rbs[1];
  depth_rb = rbs[2];
  glBindRenderbuffer(GL_RENDERBUFFER, color_rb);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, id_rb);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_R32UI, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, id_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
  const GLenum draw_buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, draw_buffers);
  const GLenum fb_status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (fb_status != GL_FRAMEBUFFER_COMPLETE) {
    return absl::InternalError(absl::StrCat("framebuffer incomplete: 0x", absl::Hex(fb_status)));
  }
  glViewport(0, 0, width, height);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);  // mirrored rows flip the winding; meshes are closed anyway
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  rgba.resize(static_cast<size_t>(width) * height * 4);
  if (GLenum err = glGetError(); err != GL_NO_ERROR) {
    return absl::InternalError(absl::StrCat("GL setup error 0x", absl::Hex(err)));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Renderer>> Renderer::Create(const RendererOptions& options) {
  absl::Status valid = options.Validate();
  if (!valid.ok()) return valid;
  auto impl = std::make_unique<Impl>();
  absl::Status s = impl->Init(options);
  if (!s.ok()) return s;
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;
int Renderer::width() const { return impl_->width; }
int Renderer::height() const { return impl_->height; }
const GlContext& Renderer::context() const { return *impl_->gl; }

absl::Status Renderer::Impl::Resolve(const RenderScene& scene) {
  resolved.assign(scene.instances.size(), nullptr);
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const RenderInstance& inst = scene.instances[i];
    if (!inst.visible) continue;
    auto it = classes.find(inst.class_name);
    if (it == classes.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("instance ", inst.handle, ": class '", inst.class_name, "' has no mesh"));
    }
    resolved[i] = &it->second;
  }
  return absl::OkStatus();
}

void Renderer::Impl::Clear() {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  const GLfloat sky[] = {0.62f, 0.72f, 0.82f, 1.0f};
  const GLuint none[] = {0, 0, 0, 0};
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, sky);
  glClearBufferuiv(GL_COLOR, 1, none);
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
}

void Renderer::Impl::Draw(const RenderInstance& inst, const GpuClass& gpu, const CameraPose& camera,
                          const Mat4& vp) {
  const Mat4 base = InstanceMatrix(inst, camera);
  glUniform1ui(u_id, inst.handle);
  for (const Segment& seg : gpu.segments) {
    Mat4 model = base;
    if (seg.motion != PartMotion::kFixed && inst.open_fraction > 0) {
      // motions act in metric local space: T R [motion] S
      Mat4 local = Translation(inst.center) * RotationY(inst.yaw_deg);
      if (inst.camera_attached) local = CameraToWorld(camera) * local;
      model = local * MotionMatrix(seg, inst) * Scaling(inst.extents);
    }
    const Mat4 mvp = vp * model;
    const std::array<float, 9> nm = NormalMatrix(model);
    glUniformMatrix4fv(u_mvp, 1, GL_FALSE, mvp.m.data());
    glUniformMatrix3fv(u_normal, 1, GL_FALSE, nm.data());
    glDrawElementsBaseVertex(GL_TRIANGLES, seg.count, GL_UNSIGNED_INT,
                             reinterpret_cast<const void*>(static_cast<uintptr_t>(seg.first_index * 4)),
                             seg.base_vertex);
  }
}

void Renderer::Impl::ReadBack(RenderedView* view) {
  const size_t pixels = static_cast<size_t>(width) * height;
  view->width = width;
  view->height = height;
  view->rgb.resize(pixels * 3);
  view->instances.width = width;
  view->instances.height = height;
  view->instances.handles.resize(pixels);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, width, height, GL_RED_INTEGER, GL_UNSIGNED_INT, view->instances.handles.data());
  const uint8_t* src = rgba.data();
  uint8_t* dst = view->rgb.data();
  for (size_t p = 0; p < pixels; ++p) {
    dst[3 * p] = src[4 * p];
    dst[3 * p + 1] = src[4 * p + 1];
    dst[3 * p + 2] = src[4 * p + 2];
  }
}

absl::Status Renderer::Render(const RenderScene& scene, const CameraPose& camera, RenderedView* view) {
  Impl& r = *impl_;
  // resolve every class first so a bad scene changes nothing
  if (absl::Status s = r.Resolve(scene); !s.ok()) return s;
  const Mat4 view_m = ViewMatrix(camera);
  const Mat4 vp = ProjectionMatrix(r.width, r.height) * view_m;
  const float tan_half = std::tan(kHorizontalFovDeg * 0.5f * 3.14159265f / 180.0f);
  const float tan_half_y = tan_half * static_cast<float>(r.height) / static_cast<float>(r.width);
  r.Clear();
  glUseProgram(r.program);
  glBindVertexArray(r.vao);
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    if (r.resolved[i] == nullptr) continue;
    const RenderInstance& inst = scene.instances[i];
    // skip instances whose bounding sphere is outside the view frustum
    if (!inst.camera_attached && OutsideFrustum(inst, view_m, tan_half, tan_half_y)) continue;
    r.Draw(inst, *r.resolved[i], camera, vp);
  }
  r.ReadBack(view);
  if (GLenum err = glGetError(); err != GL_NO_ERROR) {
    return absl::InternalError(absl::StrCat("GL render error 0x", absl::Hex(err)));
  }
  return absl::OkStatus();
}

}  // namespace embert::sim::render
