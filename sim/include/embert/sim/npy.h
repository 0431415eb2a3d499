// Reader for NumPy .npy files (format versions 1.0-3.0), enough for ALFRED's
// FloorPlanN-layout.npy: little-endian float64/float32/int64/int32 arrays in
// C order. Untrusted input: every header field is checked.
#ifndef EMBERT_SIM_NPY_H_
#define EMBERT_SIM_NPY_H_

#include <cstdint>
#include <string>
#include <vector>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"

namespace embert::sim {

// A dense array converted to double, with its shape (row-major).
struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<double> values;  // product(shape) elements
};

// Parses the bytes of a .npy file. Refuses Fortran order, big-endian or
// unsupported dtypes, malformed headers and payloads whose size does not match
// the shape; the error says which.
absl::StatusOr<NpyArray> ParseNpy(absl::string_view bytes);

// Reads and parses the file at `path`.
absl::StatusOr<NpyArray> ReadNpyFile(const std::string& path);

}  // namespace embert::sim

#endif  // EMBERT_SIM_NPY_H_
