#include "embert/sim/render/camera.h"

#include <cmath>
#include <numbers>

namespace embert::sim::render {
namespace {

float Radians(float deg) { return deg * std::numbers::pi_v<float> / 180.0f; }
float Dot(const Vec3f& a, const Vec3f& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

Mat4 Mat4::operator*(const Mat4& o) const {
  Mat4 r;
  for (int c = 0; c < 4; ++c) {
    for (int row = 0; row < 4; ++row) {
      float s = 0;
      for (int k = 0; k < 4; ++k) s += m[k * 4 + row] * o.m[c * 4 + k];
      r.m[c * 4 + row] = s;
    }
  }
  return r;
}

Vec3f Mat4::TransformPoint(const Vec3f& p) const {
  Vec3f out;
  for (int row = 0; row < 3; ++row) {
    out[row] = m[row] * p[0] + m[4 + row] * p[1] + m[8 + row] * p[2] + m[12 + row];
  }
  return out;
}

Mat4 Translation(const Vec3f& t) {
  Mat4 r;
  r.m[12] = t[0];
  r.m[13] = t[1];
  r.m[14] = t[2];
  return r;
}

Mat4 Scaling(const Vec3f& s) {
  Mat4 r;
  r.m[0] = s[0];
  r.m[5] = s[1];
  r.m[10] = s[2];
  return r;
}

Mat4 RotationY(float deg) {
  // x' = x cos + z sin, z' = -x sin + z cos: (0, 0, 1) -> (sin, 0, cos)
  const float c = std::cos(Radians(deg)), s = std::sin(Radians(deg));
  Mat4 r;
  r.m[0] = c;
  r.m[2] = -s;
  r.m[8] = s;
  r.m[10] = c;
  return r;
}

Mat4 RotationX(float deg) {
  // y' = y cos - z sin, z' = y sin + z cos
  const float c = std::cos(Radians(deg)), s = std::sin(Radians(deg));
  Mat4 r;
  r.m[5] = c;
  r.m[6] = s;
  r.m[9] = -s;
  r.m[10] = c;
  return r;
}

CameraBasis BasisOf(const CameraPose& camera) {
  const float cy = std::cos(Radians(camera.yaw_deg)), sy = std::sin(Radians(camera.yaw_deg));
  const float ch = std::cos(Radians(camera.horizon_deg)), sh = std::sin(Radians(camera.horizon_deg));
  // positive horizon tilts the view down; yaw turns clockwise seen from above
  return {{cy, 0, -sy}, {sy * sh, ch, cy * sh}, {sy * ch, -sh, cy * ch}};
}

Mat4 ViewMatrix(const CameraPose& camera) {
  const CameraBasis b = BasisOf(camera);
  const Vec3f eye = {camera.x, camera.y, camera.z};
  Mat4 v;
  for (int i = 0; i < 3; ++i) {
    v.m[i * 4 + 0] = b.right[i];
    v.m[i * 4 + 1] = b.up[i];
    v.m[i * 4 + 2] = -b.forward[i];
  }
  v.m[12] = -Dot(b.right, eye);
  v.m[13] = -Dot(b.up, eye);
  v.m[14] = Dot(b.forward, eye);
  return v;
}

Mat4 ProjectionMatrix(int width, int height, float horizontal_fov_deg) {
  const float fx = 1.0f / std::tan(Radians(horizontal_fov_deg) * 0.5f);
  const float fy = fx * static_cast<float>(width) / static_cast<float>(height);
  Mat4 p;
  p.m[0] = fx;
  p.m[5] = -fy;  // rows grow downwards: glReadPixels then returns the top row first
  p.m[10] = (kFarPlane + kNearPlane) / (kNearPlane - kFarPlane);
  p.m[11] = -1.0f;
  p.m[14] = 2.0f * kFarPlane * kNearPlane / (kNearPlane - kFarPlane);
  p.m[15] = 0.0f;
  return p;
}

Mat4 CameraToWorld(const CameraPose& camera) {
  const CameraBasis b = BasisOf(camera);
  Mat4 t;
  for (int i = 0; i < 3; ++i) {
    t.m[0 + i] = b.right[i];
    t.m[4 + i] = b.up[i];
    t.m[8 + i] = b.forward[i];
  }
  t.m[12] = camera.x;
  t.m[13] = camera.y;
  t.m[14] = camera.z;
  return t;
}

std::optional<std::array<float, 2>> ProjectToPixel(const CameraPose& camera, const Vec3f& world, int width,
                                                   int height) {
  const Vec3f e = ViewMatrix(camera).TransformPoint(world);
  const float depth = -e[2];
  if (depth < kNearPlane) return std::nullopt;
  const float fx = 1.0f / std::tan(Radians(kHorizontalFovDeg) * 0.5f);
  const float fy = fx * static_cast<float>(width) / static_cast<float>(height);
  const float ndc_x = fx * e[0] / depth, ndc_y = fy * e[1] / depth;
  return std::array<float, 2>{(ndc_x + 1.0f) * 0.5f * static_cast<float>(width),
                              (1.0f - ndc_y) * 0.5f * static_cast<float>(height)};
}

Mat4 InstanceMatrix(const RenderInstance& instance, const CameraPose& camera) {
  Mat4 local = Translation(instance.center) * RotationY(instance.yaw_deg);
  if (instance.camera_attached) local = CameraToWorld(camera) * local;
  return local * Scaling(instance.extents);
}

}  // namespace embert::sim::render
