#include "embert/model/safetensors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <fstream>
#include <limits>

#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace embert::model {
namespace {

using nlohmann::json;

constexpr DType kAllDTypes[] = {DType::kF32, DType::kF16, DType::kBF16, DType::kI32,
                                DType::kI16, DType::kU8,  DType::kI8};

absl::StatusOr<DType> ParseDType(const std::string& name, const std::string& s) {
  for (DType d : kAllDTypes) {
    if (s == DTypeName(d)) return d;
  }
  return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "': dtype '", s,
                                                 "' is not supported (F32, F16, BF16, I32, I16, U8 or I8)"));
}

absl::Status ParseEntry(const std::string& name, const json& e, uint64_t data_size, TensorInfo* t) {
  if (!e.is_object())
    return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "': entry must be an object"));
  auto dt = e.find("dtype");
  auto sh = e.find("shape");
  auto off = e.find("data_offsets");
  if (dt == e.end() || !dt->is_string() || sh == e.end() || !sh->is_array() || off == e.end() ||
      !off->is_array() || off->size() != 2) {
    return absl::InvalidArgumentError(absl::StrCat(
        "tensor '", name, "': entry needs 'dtype' (string), 'shape' (array), 'data_offsets' ([begin, end])"));
  }
  t->name = name;
  auto dtype = ParseDType(name, dt->get<std::string>());
  if (!dtype.ok()) return dtype.status();
  t->dtype = *dtype;
  if (sh->size() > 8)
    return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "': rank ", sh->size(), " > 8"));
  uint64_t numel = 1;
  for (const json& d : *sh) {
    if (!d.is_number_unsigned()) {
      return absl::InvalidArgumentError(
          absl::StrCat("tensor '", name, "': shape entries must be non-negative integers"));
    }
    const uint64_t n = d.get<uint64_t>();
    if (n > data_size || (n != 0 && numel > data_size / n)) {
      return absl::InvalidArgumentError(
          absl::StrCat("tensor '", name, "': shape larger than the data buffer (", data_size, " bytes)"));
    }
    numel *= n;
    t->shape.push_back(static_cast<int64_t>(n));
  }
  for (int i = 0; i < 2; ++i) {
    if (!(*off)[i].is_number_unsigned()) {
      return absl::InvalidArgumentError(
          absl::StrCat("tensor '", name, "': data_offsets must be non-negative integers"));
    }
  }
  t->begin = (*off)[0].get<uint64_t>();
  t->end = (*off)[1].get<uint64_t>();
  if (t->begin > t->end || t->end > data_size) {
    return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "': data_offsets [", t->begin, ", ",
                                                   t->end, "] outside the data buffer of ", data_size,
                                                   " bytes"));
  }
  const uint64_t want = numel * static_cast<uint64_t>(DTypeSize(t->dtype));
  if (t->end - t->begin != want) {
    return absl::InvalidArgumentError(
        absl::StrCat("tensor '", name, "': ", t->end - t->begin, " bytes for a shape that needs ", want));
  }
  return absl::OkStatus();
}

}  // namespace

const char* DTypeName(DType d) {
  switch (d) {
    case DType::kF32:
      return "F32";
    case DType::kF16:
      return "F16";
    case DType::kBF16:
      return "BF16";
    case DType::kI32:
      return "I32";
    case DType::kI16:
      return "I16";
    case DType::kU8:
      return "U8";
    case DType::kI8:
      return "I8";
  }
  return "?";
}

int DTypeSize(DType d) {
  switch (d) {
    case DType::kF32:
    case DType::kI32:
      return 4;
    case DType::kF16:
    case DType::kBF16:
    case DType::kI16:
      return 2;
    case DType::kU8:
    case DType::kI8:
      return 1;
  }
  return 0;
}

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

float HalfToFloat(uint16_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1f;
  uint32_t man = h & 0x3ffu;
  uint32_t bits;
  if (exp == 0) {
    if (man == 0) {
      bits = sign;
    } else {
      // subnormal: normalise
      exp = 127 - 15 + 1;
      while ((man & 0x400u) == 0) {
        man <<= 1;
        --exp;
      }
      man &= 0x3ffu;
      bits = sign | (exp << 23) | (man << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (man << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (man << 13);
  }
  return std::bit_cast<float>(bits);
}

uint16_t FloatToHalf(float f) {
  const uint32_t x = std::bit_cast<uint32_t>(f);
  const uint32_t sign = (x >> 16) & 0x8000u;
  const int exp = static_cast<int>((x >> 23) & 0xff) - 127 + 15;
  uint32_t man = x & 0x7fffffu;
  if (((x >> 23) & 0xff) == 0xff) return static_cast<uint16_t>(sign | 0x7c00u | (man ? 0x200u : 0));
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00u);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    man |= 0x800000u;
    const int shift = 14 - exp;
    uint32_t half = man >> shift;
    const uint32_t rem = man & ((1u << shift) - 1);
    const uint32_t mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (half & 1))) ++half;
    return static_cast<uint16_t>(sign | half);
  }
  uint32_t half = sign | (static_cast<uint32_t>(exp) << 10) | (man >> 13);
  const uint32_t rem = man & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (half & 1))) ++half;
  return static_cast<uint16_t>(half);
}

float BFloat16ToFloat(uint16_t b) { return std::bit_cast<float>(static_cast<uint32_t>(b) << 16); }

absl::StatusOr<SafetensorsHeader> ParseSafetensorsHeader(std::span<const uint8_t> file) {
  if (file.size() < 8) {
    return absl::InvalidArgumentError(
        absl::StrCat("safetensors: file of ", file.size(), " bytes is shorter than the 8-byte header size"));
  }
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | file[i];
  if (n > kMaxSafetensorsHeaderBytes) {
    return absl::InvalidArgumentError(absl::StrCat("safetensors: header size ", n, " exceeds the limit of ",
                                                   kMaxSafetensorsHeaderBytes, " bytes"));
  }
  if (n > file.size() - 8) {
    return absl::InvalidArgumentError(absl::StrCat("safetensors: header size ", n, " exceeds the file (",
                                                   file.size() - 8,
                                                   " bytes after the size field); truncated?"));
  }
  if (n < 2 || file[8] != '{') return absl::InvalidArgumentError("safetensors: header must be a JSON object");
  const char* text = reinterpret_cast<const char*>(file.data() + 8);
  json j = json::parse(text, text + n, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object())
    return absl::InvalidArgumentError("safetensors: header is not a valid JSON object");

  SafetensorsHeader h;
  h.data_offset = 8 + n;
  const uint64_t data_size = file.size() - h.data_offset;
  for (const auto& [key, value] : j.items()) {
    if (key == "__metadata__") {
      if (!value.is_object())
        return absl::InvalidArgumentError("safetensors: __metadata__ must be an object");
      for (const auto& [mk, mv] : value.items()) {
        if (!mv.is_string()) {
          return absl::InvalidArgumentError(
              absl::StrCat("safetensors: __metadata__ value for '", mk, "' must be a string"));
        }
        h.metadata[mk] = mv.get<std::string>();
      }
      continue;
    }
    TensorInfo t;
    if (absl::Status st = ParseEntry(key, value, data_size, &t); !st.ok())
      return absl::InvalidArgumentError(absl::StrCat("safetensors: ", st.message()));
    h.tensors.push_back(std::move(t));
  }
  // no two tensors share bytes
  std::vector<const TensorInfo*> by_offset;
  for (const TensorInfo& t : h.tensors) {
    if (t.end > t.begin) by_offset.push_back(&t);
  }
  std::sort(by_offset.begin(), by_offset.end(),
            [](const TensorInfo* a, const TensorInfo* b) { return a->begin < b->begin; });
  for (size_t i = 1; i < by_offset.size(); ++i) {
    if (by_offset[i]->begin < by_offset[i - 1]->end) {
      return absl::InvalidArgumentError(absl::StrCat("safetensors: tensors '", by_offset[i - 1]->name,
                                                     "' and '", by_offset[i]->name, "' overlap"));
    }
  }
  std::sort(h.tensors.begin(), h.tensors.end(),
            [](const TensorInfo& a, const TensorInfo& b) { return a.name < b.name; });
  for (TensorInfo& t : h.tensors) t.data = file.data() + h.data_offset + t.begin;
  return h;
}

absl::StatusOr<std::unique_ptr<SafetensorsFile>> SafetensorsFile::Open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::NotFoundError(absl::StrCat("cannot open ", path, ": ", std::strerror(errno)));
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    return absl::InternalError(absl::StrCat("cannot stat ", path));
  }
  std::unique_ptr<SafetensorsFile> f(new SafetensorsFile());
  f->map_size_ = static_cast<size_t>(st.st_size);
  if (f->map_size_ > 0) {
    void* p = ::mmap(nullptr, f->map_size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      ::close(fd);
      return absl::InternalError(absl::StrCat("cannot mmap ", path, ": ", std::strerror(errno)));
    }
    f->map_ = p;
  }
  ::close(fd);
  auto h =
      ParseSafetensorsHeader(std::span<const uint8_t>(static_cast<const uint8_t*>(f->map_), f->map_size_));
  if (!h.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", h.status().message()));
  f->header_ = std::move(*h);
  return f;
}

absl::StatusOr<std::unique_ptr<SafetensorsFile>> SafetensorsFile::FromBytes(std::string bytes) {
  std::unique_ptr<SafetensorsFile> f(new SafetensorsFile());
  f->bytes_ = std::move(bytes);
  auto h = ParseSafetensorsHeader(
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(f->bytes_.data()), f->bytes_.size()));
  if (!h.ok()) return h.status();
  f->header_ = std::move(*h);
  return f;
}

SafetensorsFile::~SafetensorsFile() {
  if (map_ != nullptr) ::munmap(map_, map_size_);
}

const TensorInfo* SafetensorsFile::Find(std::string_view name) const {
  auto it = std::lower_bound(header_.tensors.begin(), header_.tensors.end(), name,
                             [](const TensorInfo& t, std::string_view n) { return t.name < n; });
  if (it == header_.tensors.end() || it->name != name) return nullptr;
  return &*it;
}

namespace {

// element i of t's little-endian data as T
template <typename T>
T Element(const TensorInfo& t, int64_t i) {
  T v;
  std::memcpy(&v, t.data + static_cast<size_t>(i) * sizeof(T), sizeof(T));
  return v;
}

}  // namespace

void SafetensorsFile::ToFloat(const TensorInfo& t, std::span<float> out) {
  const int64_t n = t.numel();
  if (t.dtype == DType::kF32) {
    std::memcpy(out.data(), t.data, static_cast<size_t>(n) * 4);
    return;
  }
  for (int64_t i = 0; i < n; ++i) {
    switch (t.dtype) {
      case DType::kF16:
        out[i] = HalfToFloat(Element<uint16_t>(t, i));
        break;
      case DType::kBF16:
        out[i] = BFloat16ToFloat(Element<uint16_t>(t, i));
        break;
      case DType::kI32:
        out[i] = static_cast<float>(Element<int32_t>(t, i));
        break;
      case DType::kI16:
        out[i] = static_cast<float>(Element<int16_t>(t, i));
        break;
      case DType::kU8:
        out[i] = static_cast<float>(Element<uint8_t>(t, i));
        break;
      case DType::kI8:
        out[i] = static_cast<float>(Element<int8_t>(t, i));
        break;
      case DType::kF32:
        break;
    }
  }
}

absl::StatusOr<std::vector<float>> SafetensorsFile::ReadFloat(std::string_view name) const {
  const TensorInfo* t = Find(name);
  if (t == nullptr) return absl::NotFoundError(absl::StrCat("tensor '", std::string(name), "' is missing"));
  std::vector<float> out(static_cast<size_t>(t->numel()));
  ToFloat(*t, out);
  return out;
}

void SafetensorsWriter::Add(const std::string& name, std::vector<int64_t> shape,
                            std::span<const float> values) {
  std::string bytes(values.size() * 4, '\0');
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  entries_[name] = Entry{DType::kF32, std::move(shape), std::move(bytes)};
}

void SafetensorsWriter::AddRaw(const std::string& name, DType dtype, std::vector<int64_t> shape,
                               std::string bytes) {
  entries_[name] = Entry{dtype, std::move(shape), std::move(bytes)};
}

std::string SafetensorsWriter::Serialize() const {
  json h = json::object();
  if (!metadata_.empty()) h["__metadata__"] = metadata_;
  uint64_t offset = 0;
  for (const auto& [name, e] : entries_) {
    h[name] = {{"dtype", DTypeName(e.dtype)},
               {"shape", e.shape},
               {"data_offsets", {offset, offset + e.bytes.size()}}};
    offset += e.bytes.size();
  }
  std::string text = h.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out(8, '\0');
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += text;
  out.reserve(out.size() + offset);
  for (const auto& [name, e] : entries_) out += e.bytes;
  return out;
}

absl::Status SafetensorsWriter::Write(const std::string& path) const {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return absl::InternalError(absl::StrCat("cannot write ", path));
  const std::string bytes = Serialize();
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) return absl::InternalError(absl::StrCat("short write to ", path));
  return absl::OkStatus();
}

}  // namespace embert::model
