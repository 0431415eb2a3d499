// Safetensors files: a memory-mapped, fully validated reader and a writer.
//
// Format: u64 little-endian header size N, N bytes of JSON header, then the
// data buffer. The header maps each tensor name to
// {"dtype": "F32"|"F16"|"BF16"|"I32"|"I16"|"U8"|"I8", "shape": [...], "data_offsets": [begin, end]}
// (offsets relative to the data buffer) and may hold "__metadata__": {str: str}.
#ifndef EMBERT_MODEL_SAFETENSORS_H_
#define EMBERT_MODEL_SAFETENSORS_H_

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace embert::model {

// The dtypes the reader and writer know: the float ones (model weights), I8 (int8
// model weights) and the integer ones of `embert-sim datagen`'s training shards.
// What a tensor may be is the reader's caller's business (the model's loader).
enum class DType { kF32, kF16, kBF16, kI32, kI16, kU8, kI8 };
const char* DTypeName(DType dtype);
int DTypeSize(DType dtype);

inline constexpr uint64_t kMaxSafetensorsHeaderBytes = 100ull << 20;

struct TensorInfo {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;    // byte offsets in the data buffer
  const uint8_t* data = nullptr;  // begin of the tensor's bytes (set by the file)
  int64_t numel() const;
};

struct SafetensorsHeader {
  std::vector<TensorInfo> tensors;  // sorted by name
  std::map<std::string, std::string> metadata;
  uint64_t data_offset = 0;  // where the data buffer starts in the file
};

// Parses and validates the header of a whole file's bytes: header size within
// the file and kMaxSafetensorsHeaderBytes, JSON shape, supported dtypes,
// shape x dtype size == byte length, offsets inside the data buffer, no two
// tensors overlapping. Errors name the tensor and the offending value.
absl::StatusOr<SafetensorsHeader> ParseSafetensorsHeader(std::span<const uint8_t> file);

// A read-only view of a safetensors file (memory-mapped) or buffer. Tensor
// data pointers stay valid for the object's lifetime.
class SafetensorsFile {
 public:
  static absl::StatusOr<std::unique_ptr<SafetensorsFile>> Open(const std::string& path);
  static absl::StatusOr<std::unique_ptr<SafetensorsFile>> FromBytes(std::string bytes);
  ~SafetensorsFile();
  SafetensorsFile(const SafetensorsFile&) = delete;
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;

  const std::vector<TensorInfo>& tensors() const { return header_.tensors; }
  const std::map<std::string, std::string>& metadata() const { return header_.metadata; }
  const TensorInfo* Find(std::string_view name) const;  // nullptr if absent

  // Converts a tensor of any dtype to float32 into `out` (out.size() == numel()).
  static void ToFloat(const TensorInfo& t, std::span<float> out);
  // A whole tensor as float32; NOT_FOUND naming the tensor if absent.
  absl::StatusOr<std::vector<float>> ReadFloat(std::string_view name) const;

 private:
  SafetensorsFile() = default;
  SafetensorsHeader header_;
  std::string bytes_;    // owned buffer (FromBytes)
  void* map_ = nullptr;  // mmap'ed file (Open)
  size_t map_size_ = 0;
};

// Collects tensors and writes a safetensors file (sorted names, 8-byte aligned data).
// The one safetensors writer of the project: it lives in the small library
// embert_safetensors (this file and safetensors.cc only, no Eigen) so that
// embert-sim links it without the model.
class SafetensorsWriter {
 public:
  // F32 tensor; values.size() must equal the product of shape.
  void Add(const std::string& name, std::vector<int64_t> shape, std::span<const float> values);
  // Any dtype, raw little-endian bytes.
  void AddRaw(const std::string& name, DType dtype, std::vector<int64_t> shape, std::string bytes);
  void SetMetadata(const std::string& key, const std::string& value) { metadata_[key] = value; }
  std::string Serialize() const;
  absl::Status Write(const std::string& path) const;

 private:
  struct Entry {
    DType dtype;
    std::vector<int64_t> shape;
    std::string bytes;
  };
  std::map<std::string, Entry> entries_;
  std::map<std::string, std::string> metadata_;
};

// IEEE half / bfloat16 to float.
float HalfToFloat(uint16_t h);
float BFloat16ToFloat(uint16_t b);
uint16_t FloatToHalf(float f);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SAFETENSORS_H_
