#include "mesh_builder.h"

#include <cmath>
#include <cstdint>
#include <numbers>

namespace embert::sim::render {
namespace {

uint32_t AddVertex(MeshPart* part, Vec3 p, Vec3 n) {
  const auto index = static_cast<uint32_t>(part->positions.size() / 3);
  part->positions.insert(part->positions.end(), p.begin(), p.end());
  const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  const float inv = len > 0 ? 1.0f / len : 0.0f;
  part->normals.insert(part->normals.end(), {n[0] * inv, n[1] * inv, n[2] * inv});
  return index;
}

void AddTriangle(MeshPart* part, uint32_t a, uint32_t b, uint32_t c) {
  part->indices.insert(part->indices.end(), {a, b, c});
}

// maps (u, v, w) with w along `axis` to (x, y, z)
Vec3 Axis(int axis, float u, float v, float w) {
  if (axis == 0) return {w, u, v};
  if (axis == 1) return {u, w, v};
  return {u, v, w};
}

}  // namespace

void AddBox(MeshPart* part, Vec3 lo, Vec3 hi) {
  // one quad per face with its own normal: [6 faces] x [4 corners]
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      Vec3 n = {0, 0, 0};
      n[axis] = side == 0 ? -1.0f : 1.0f;
      uint32_t idx[4];
      for (int k = 0; k < 4; ++k) {
        Vec3 p;
        p[axis] = side == 0 ? lo[axis] : hi[axis];
        p[a] = (k == 1 || k == 2) ? hi[a] : lo[a];
        p[b] = (k >= 2) ? hi[b] : lo[b];
        idx[k] = AddVertex(part, p, n);
      }
      AddTriangle(part, idx[0], idx[1], idx[2]);
      AddTriangle(part, idx[0], idx[2], idx[3]);
    }
  }
}

void AddCylinder(MeshPart* part, int axis, Vec3 base, float length, float r_bottom, float r_top,
                 int segments) {
  const float two_pi = 2.0f * std::numbers::pi_v<float>;
  const float slope = (r_bottom - r_top) / length;
  const Vec3 b0 = base;
  auto at = [&](float u, float v, float w) {
    Vec3 d = Axis(axis, u, v, w);
    return Vec3{b0[0] + d[0], b0[1] + d[1], b0[2] + d[2]};
  };
  // side wall: [segments + 1] x [bottom, top]
  const uint32_t first = static_cast<uint32_t>(part->positions.size() / 3);
  for (int i = 0; i <= segments; ++i) {
    const float t = two_pi * static_cast<float>(i) / static_cast<float>(segments);
    const float c = std::cos(t), s = std::sin(t);
    const Vec3 n = Axis(axis, c, s, slope);
    AddVertex(part, at(r_bottom * c, r_bottom * s, 0), n);
    AddVertex(part, at(r_top * c, r_top * s, length), n);
  }
  for (int i = 0; i < segments; ++i) {
    const uint32_t k = first + 2 * static_cast<uint32_t>(i);
    AddTriangle(part, k, k + 2, k + 1);
    AddTriangle(part, k + 1, k + 2, k + 3);
  }
  // caps: a fan around the centre of each end
  for (int end = 0; end < 2; ++end) {
    const float r = end == 0 ? r_bottom : r_top;
    if (r <= 0) continue;
    const float w = end == 0 ? 0.0f : length;
    const Vec3 n = Axis(axis, 0, 0, end == 0 ? -1.0f : 1.0f);
    const uint32_t center = AddVertex(part, at(0, 0, w), n);
    for (int i = 0; i <= segments; ++i) {
      const float t = two_pi * static_cast<float>(i) / static_cast<float>(segments);
      AddVertex(part, at(r * std::cos(t), r * std::sin(t), w), n);
    }
    for (int i = 0; i < segments; ++i) {
      const uint32_t k = center + 1 + static_cast<uint32_t>(i);
      if (end == 0)
        AddTriangle(part, center, k + 1, k);
      else
        AddTriangle(part, center, k, k + 1);
    }
  }
}

void AddOpenCylinder(MeshPart* part, Vec3 base, float length, float r_bottom, float r_top, float t,
                     int segments, bool floor) {
  const float two_pi = 2.0f * std::numbers::pi_v<float>;
  const float slope = (r_bottom - r_top) / length;
  auto ring = [&](float c, float s, float r, float y) {
    return Vec3{base[0] + r * c, base[1] + y, base[2] + r * s};
  };
  // outer wall (normals out), inner wall (normals in), rim (normals up):
  // [segments + 1] x [bottom, top] vertices each
  for (int wall = 0; wall < 3; ++wall) {
    const uint32_t first = static_cast<uint32_t>(part->positions.size() / 3);
    for (int i = 0; i <= segments; ++i) {
      const float a = two_pi * static_cast<float>(i) / static_cast<float>(segments);
      const float c = std::cos(a), s = std::sin(a);
      if (wall == 0) {
        AddVertex(part, ring(c, s, r_bottom, 0), {c, slope, s});
        AddVertex(part, ring(c, s, r_top, length), {c, slope, s});
      } else if (wall == 1) {
        AddVertex(part, ring(c, s, r_bottom - t, floor ? t : 0), {-c, -slope, -s});
        AddVertex(part, ring(c, s, r_top - t, length), {-c, -slope, -s});
      } else {
        AddVertex(part, ring(c, s, r_top - t, length), {0, 1, 0});
        AddVertex(part, ring(c, s, r_top, length), {0, 1, 0});
      }
    }
    for (int i = 0; i < segments; ++i) {
      const uint32_t k = first + 2 * static_cast<uint32_t>(i);
      AddTriangle(part, k, k + 2, k + 1);
      AddTriangle(part, k + 1, k + 2, k + 3);
    }
  }
  // the floor: a solid disc of thickness t
  if (floor) AddCylinder(part, 1, base, t, r_bottom, r_bottom - t * (r_bottom - r_top) / length, segments);
}

void AddEllipsoid(MeshPart* part, Vec3 center, Vec3 radii, int stacks, int slices) {
  const float pi = std::numbers::pi_v<float>;
  const uint32_t first = static_cast<uint32_t>(part->positions.size() / 3);
  // grid of [stacks + 1] x [slices + 1] vertices from the south to the north pole
  for (int i = 0; i <= stacks; ++i) {
    const float phi = -0.5f * pi + pi * static_cast<float>(i) / static_cast<float>(stacks);
    for (int j = 0; j <= slices; ++j) {
      const float theta = 2.0f * pi * static_cast<float>(j) / static_cast<float>(slices);
      const Vec3 unit = {std::cos(phi) * std::cos(theta), std::sin(phi), std::cos(phi) * std::sin(theta)};
      const Vec3 p = {center[0] + radii[0] * unit[0], center[1] + radii[1] * unit[1],
                      center[2] + radii[2] * unit[2]};
      const Vec3 n = {unit[0] / radii[0], unit[1] / radii[1], unit[2] / radii[2]};
      AddVertex(part, p, n);
    }
  }
  const auto row = static_cast<uint32_t>(slices + 1);
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const uint32_t k = first + static_cast<uint32_t>(i) * row + static_cast<uint32_t>(j);
      AddTriangle(part, k, k + row, k + 1);
      AddTriangle(part, k + 1, k + row, k + row + 1);
    }
  }
}

void AddHollowBox(MeshPart* part, Vec3 lo, Vec3 hi, float t, bool open_top) {
  AddBox(part, lo, {hi[0], lo[1] + t, hi[2]});                     // bottom
  AddBox(part, {lo[0], lo[1], lo[2]}, {lo[0] + t, hi[1], hi[2]});  // left
  AddBox(part, {hi[0] - t, lo[1], lo[2]}, {hi[0], hi[1], hi[2]});  // right
  AddBox(part, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], lo[2] + t});  // back
  if (open_top) {
    AddBox(part, {lo[0], lo[1], hi[2] - t}, {hi[0], hi[1], hi[2]});  // front
  } else {
    AddBox(part, {lo[0], hi[1] - t, lo[2]}, {hi[0], hi[1], hi[2]});  // top
  }
}

}  // namespace embert::sim::render
