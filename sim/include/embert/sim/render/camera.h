// The agent's pinhole camera: 300x300, 90 deg horizontal field of view, at the
// agent's eye with its yaw and horizon (render_scene.h has the axes). Pixel
// coordinates: column right, row down, pixel (c, r) covers [c, c+1) x [r, r+1).
#ifndef EMBERT_SIM_RENDER_CAMERA_H_
#define EMBERT_SIM_RENDER_CAMERA_H_

#include <array>
#include <optional>

#include "embert/sim/render/render_scene.h"

namespace embert::sim::render {

using Vec3f = std::array<float, 3>;

// Column-major 4x4 matrix (OpenGL layout): m[col * 4 + row].
struct Mat4 {
  std::array<float, 16> m = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  Mat4 operator*(const Mat4& o) const;
  Vec3f TransformPoint(const Vec3f& p) const;  // w = 1, no division
};

Mat4 Translation(const Vec3f& t);
Mat4 Scaling(const Vec3f& s);
Mat4 RotationY(float deg);  // yaw convention: +z turns towards +x
Mat4 RotationX(float deg);  // +y turns towards +z

// The camera's right, up and forward unit vectors in world coordinates.
struct CameraBasis {
  Vec3f right, up, forward;
};
CameraBasis BasisOf(const CameraPose& camera);

inline constexpr float kNearPlane = 0.05f;
inline constexpr float kFarPlane = 40.0f;

// world -> eye (x right, y up, looking down -z)
Mat4 ViewMatrix(const CameraPose& camera);
// eye -> clip with image rows growing downwards (row 0 = top of the image)
Mat4 ProjectionMatrix(int width = kFrameWidth, int height = kFrameHeight,
                      float horizontal_fov_deg = kHorizontalFovDeg);
// camera frame (x right, y up, z forward) -> world, for held objects
Mat4 CameraToWorld(const CameraPose& camera);

// Continuous pixel coordinates (column, row) of a world point; nullopt when it
// is behind the near plane.
std::optional<std::array<float, 2>> ProjectToPixel(const CameraPose& camera, const Vec3f& world,
                                                   int width = kFrameWidth, int height = kFrameHeight);

// The model matrix of an instance's unit cube (without door motion).
Mat4 InstanceMatrix(const RenderInstance& instance, const CameraPose& camera);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_RENDER_CAMERA_H_
