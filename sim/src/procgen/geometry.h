// Shared helpers of the procedural generator: ids, rectangles on the floor
// plane, and a seeded random source (never std::random_device).
#ifndef EMBERT_SIM_SRC_PROCGEN_GEOMETRY_H_
#define EMBERT_SIM_SRC_PROCGEN_GEOMETRY_H_

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "embert/sim/object_class.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim::procgen {

// Uniform draws from an explicitly seeded mt19937_64. The distributions are
// written out here because std::uniform_int_distribution's output is not
// specified identically across standard libraries.
class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}
  uint64_t Next() { return gen_(); }
  // integer in [lo, hi]
  int Int(int lo, int hi) {
    if (hi <= lo) return lo;
    return lo + static_cast<int>(gen_() % static_cast<uint64_t>(hi - lo + 1));
  }
  // real in [0, 1)
  double Unit() { return static_cast<double>(gen_() >> 11) * (1.0 / 9007199254740992.0); }
  double Real(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  bool Chance(double p) { return Unit() < p; }
  template <typename T>
  const T& Pick(const std::vector<T>& v) {
    return v[static_cast<size_t>(Int(0, static_cast<int>(v.size()) - 1))];
  }
  template <typename T>
  void Shuffle(std::vector<T>* v) {
    for (int i = static_cast<int>(v->size()) - 1; i > 0; --i) std::swap((*v)[i], (*v)[Int(0, i)]);
  }

 private:
  std::mt19937_64 gen_;
};

// An axis-aligned rectangle on the floor plane (x, z).
struct Rect {
  double x0 = 0, z0 = 0, x1 = 0, z1 = 0;
  bool Overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && z0 < o.z1 && o.z0 < z1; }
  bool Inside(const Rect& o) const { return x0 >= o.x0 && x1 <= o.x1 && z0 >= o.z0 && z1 <= o.z1; }
};

inline Rect FootprintOf(const ObjectSpec& o) {
  return {o.center.x - o.extents.x / 2, o.center.z - o.extents.z / 2, o.center.x + o.extents.x / 2,
          o.center.z + o.extents.z / 2};
}

// ALFRED-style id "Apple|+01.17|+00.82|-01.65", unique among `taken` (a suffix is added if not).
std::string MakeObjectId(ObjectClass cls, const Vec3& center, const std::vector<ObjectSpec>& taken);

// round to millimetres so ids, JSON and worlds agree exactly
inline double Mm(double v) {
  return static_cast<double>(static_cast<int64_t>(v * 1000.0 + (v < 0 ? -0.5 : 0.5))) / 1000.0;
}

// The class's typical extents as a Vec3.
inline Vec3 ClassExtents(ObjectClass c) {
  const ObjectClassInfo& i = ClassInfo(c);
  return {i.extents[0], i.extents[1], i.extents[2]};
}

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_SRC_PROCGEN_GEOMETRY_H_
