// Fuzz target for ALFRED's mask run-length pairs (sim/mask.h): byte 0 picks
// the frame (even: 300 x 300; odd: 1 + byte 1 wide, 1 + byte 2 high), the rest
// is a list of little-endian int64 numbers [start, length, ...]. A decoded mask
// must re-encode to runs that decode to the same bits.
#include <cstring>

#include "embert/sim/mask.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  int width = embert::sim::kFrameWidth, height = embert::sim::kFrameHeight;
  size_t at = 1;
  if (data[0] % 2 == 1 && size >= 3) {
    width = 1 + data[1];
    height = 1 + data[2];
    at = 3;
  }
  std::vector<int64_t> flat((size - at) / 8);
  if (!flat.empty()) std::memcpy(flat.data(), data + at, flat.size() * 8);
  auto mask = embert::sim::DecodeMaskPairs(flat, width, height);
  if (!mask.ok()) return 0;
  FUZZ_CHECK(mask->Validate().ok(), "decoded mask invalid: %s", mask->Validate().ToString().c_str());
  int64_t inside = 0;
  for (size_t i = 1; i < flat.size(); i += 2) inside += flat[i];
  FUZZ_CHECK(mask->Count() == inside, "mask has %lld pixels, the runs %lld",
             static_cast<long long>(mask->Count()), static_cast<long long>(inside));
  auto again = embert::sim::DecodeMaskRuns(embert::sim::EncodeMaskRuns(*mask), width, height);
  FUZZ_CHECK(again.ok() && again->bits == mask->bits, "re-encoded runs do not decode to the same mask");
  return 0;
}
