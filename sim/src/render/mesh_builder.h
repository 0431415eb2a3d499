// Primitive shapes appended to a MeshPart (internal to the asset generator).
#ifndef EMBERT_SIM_SRC_RENDER_MESH_BUILDER_H_
#define EMBERT_SIM_SRC_RENDER_MESH_BUILDER_H_

#include <array>

#include "embert/sim/render/class_mesh.h"

namespace embert::sim::render {

using Vec3 = std::array<float, 3>;

// axis-aligned box between corners lo and hi
void AddBox(MeshPart* part, Vec3 lo, Vec3 hi);
// capped cylinder (or frustum when r_top != r_bottom) along `axis` (0 x, 1 y, 2 z);
// `base` is the centre of the lower cap, radii are across the other two axes
void AddCylinder(MeshPart* part, int axis, Vec3 base, float length, float r_bottom, float r_top,
                 int segments);
// open-top vessel along +y: a wall of thickness t between the outer radii
// (r_bottom at base, r_top at base + length) and the inner ones, a rim on top
// and (with `floor`) a floor of thickness t; what is inside shows from above
void AddOpenCylinder(MeshPart* part, Vec3 base, float length, float r_bottom, float r_top, float t,
                     int segments, bool floor = true);
// ellipsoid with the given centre and radii
void AddEllipsoid(MeshPart* part, Vec3 center, Vec3 radii, int stacks, int slices);
// open box (five walls of thickness t) whose open side faces +z (front) or +y (top)
void AddHollowBox(MeshPart* part, Vec3 lo, Vec3 hi, float t, bool open_top);

}  // namespace embert::sim::render

#endif  // EMBERT_SIM_SRC_RENDER_MESH_BUILDER_H_
