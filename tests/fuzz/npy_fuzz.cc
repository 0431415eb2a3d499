// Fuzz target for the .npy reader (sim/npy.h) of ALFRED's layout files: an
// accepted array holds exactly product(shape) values.
#include "embert/sim/npy.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto a = embert::sim::ParseNpy(absl::string_view(reinterpret_cast<const char*>(data), size));
  if (!a.ok()) return 0;
  int64_t n = 1;
  for (int64_t d : a->shape) {
    FUZZ_CHECK(d >= 0, "negative dimension %lld", static_cast<long long>(d));
    n *= d;
  }
  FUZZ_CHECK(static_cast<int64_t>(a->values.size()) == n, "%zu values for %lld elements", a->values.size(),
             static_cast<long long>(n));
  return 0;
}
