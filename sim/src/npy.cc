#include "embert/sim/npy.h"

#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace embert::sim {
namespace {

constexpr absl::string_view kMagic = "\x93NUMPY";
constexpr int64_t kMaxElements = int64_t{1} << 31;

// finds the value text after 'key': in a Python dict literal
absl::StatusOr<absl::string_view> DictValue(absl::string_view header, absl::string_view key) {
  const std::string quoted = absl::StrCat("'", key, "'");
  size_t pos = header.find(quoted);
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat("npy: header has no '", key, "' entry"));
  }
  pos = header.find(':', pos + quoted.size());
  if (pos == absl::string_view::npos) return absl::InvalidArgumentError("npy: malformed header dict");
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + 1));
  return rest;
}

// the header dict and the payload after the magic, version and header length
struct NpySections {
  absl::string_view header, payload;
};
absl::StatusOr<NpySections> SplitSections(absl::string_view bytes) {
  if (bytes.size() < 10 || bytes.substr(0, 6) != kMagic) {
    return absl::InvalidArgumentError("npy: missing \\x93NUMPY magic");
  }
  const auto major = static_cast<uint8_t>(bytes[6]);
  size_t header_len = 0;
  size_t offset = 0;
  if (major == 1) {
    header_len = static_cast<uint8_t>(bytes[8]) | (static_cast<uint8_t>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return absl::InvalidArgumentError("npy: truncated header length");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= size_t{static_cast<uint8_t>(bytes[8 + i])} << (8 * i);
    offset = 12;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("npy: unsupported format version ", major));
  }
  if (header_len > bytes.size() - offset) {
    return absl::InvalidArgumentError(
        absl::StrCat("npy: header length ", header_len, " exceeds file size ", bytes.size()));
  }
  return NpySections{bytes.substr(offset, header_len), bytes.substr(offset + header_len)};
}

// the element type: its 'descr' ("<f8") and its size in bytes
struct NpyDtype {
  absl::string_view descr;
  size_t item = 0;
};
absl::StatusOr<NpyDtype> ParseDtype(absl::string_view header) {
  auto descr = DictValue(header, "descr");
  if (!descr.ok()) return descr.status();
  if (descr->size() < 5 || (*descr)[0] != '\'') return absl::InvalidArgumentError("npy: malformed 'descr'");
  const size_t descr_end = descr->find('\'', 1);
  if (descr_end == absl::string_view::npos) return absl::InvalidArgumentError("npy: malformed 'descr'");
  const absl::string_view dtype = descr->substr(1, descr_end - 1);
  if (dtype == "<f8" || dtype == "<i8") return NpyDtype{dtype, 8};
  if (dtype == "<f4" || dtype == "<i4") return NpyDtype{dtype, 4};
  return absl::InvalidArgumentError(
      absl::StrCat("npy: dtype '", dtype, "' not supported (want <f8, <f4, <i8 or <i4)"));
}

// only C order is read
absl::Status CheckCOrder(absl::string_view header) {
  auto fortran = DictValue(header, "fortran_order");
  if (!fortran.ok()) return fortran.status();
  if (absl::StartsWith(*fortran, "True"))
    return absl::InvalidArgumentError("npy: Fortran order not supported");
  if (!absl::StartsWith(*fortran, "False"))
    return absl::InvalidArgumentError("npy: malformed 'fortran_order'");
  return absl::OkStatus();
}

// the 'shape' tuple into *shape; returns the element count
absl::StatusOr<int64_t> ParseShape(absl::string_view header, std::vector<int64_t>* shape) {
  auto shape_text = DictValue(header, "shape");
  if (!shape_text.ok()) return shape_text.status();
  if (shape_text->empty() || (*shape_text)[0] != '(')
    return absl::InvalidArgumentError("npy: malformed 'shape'");
  const size_t close = shape_text->find(')');
  if (close == absl::string_view::npos) return absl::InvalidArgumentError("npy: malformed 'shape'");
  int64_t count = 1;
  for (absl::string_view dim : absl::StrSplit(shape_text->substr(1, close - 1), ',')) {
    dim = absl::StripAsciiWhitespace(dim);
    if (dim.empty()) continue;
    int64_t n = 0;
    if (!absl::SimpleAtoi(dim, &n) || n < 0) {
      return absl::InvalidArgumentError(absl::StrCat("npy: bad shape dimension '", dim, "'"));
    }
    if (n != 0 && count > kMaxElements / n) {
      return absl::InvalidArgumentError(absl::StrCat("npy: array larger than ", kMaxElements, " elements"));
    }
    count *= n;
    shape->push_back(n);
  }
  return count;
}

// one little-endian element at p, as a double
double DecodeElement(const NpyDtype& dtype, const char* p) {
  double v = 0;
  if (dtype.descr == "<f8") {
    std::memcpy(&v, p, 8);
  } else if (dtype.descr == "<f4") {
    float f;
    std::memcpy(&f, p, 4);
    v = f;
  } else if (dtype.descr == "<i8") {
    int64_t n;
    std::memcpy(&n, p, 8);
    v = static_cast<double>(n);
  } else {
    int32_t n;
    std::memcpy(&n, p, 4);
    v = n;
  }
  return v;
}

}  // namespace

absl::StatusOr<NpyArray> ParseNpy(absl::string_view bytes) {
  auto sections = SplitSections(bytes);
  if (!sections.ok()) return sections.status();
  auto dtype = ParseDtype(sections->header);
  if (!dtype.ok()) return dtype.status();
  if (absl::Status s = CheckCOrder(sections->header); !s.ok()) return s;
  NpyArray array;
  auto count = ParseShape(sections->header, &array.shape);
  if (!count.ok()) return count.status();
  const absl::string_view payload = sections->payload;
  const size_t item = dtype->item;
  if (payload.size() != static_cast<size_t>(*count) * item) {
    return absl::InvalidArgumentError(absl::StrCat("npy: payload is ", payload.size(), " bytes, shape needs ",
                                                   static_cast<size_t>(*count) * item));
  }
  array.values.resize(static_cast<size_t>(*count));
  for (int64_t i = 0; i < *count; ++i) {
    array.values[static_cast<size_t>(i)] = DecodeElement(*dtype, payload.data() + i * item);
  }
  return array;
}

absl::StatusOr<NpyArray> ReadNpyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  auto array = ParseNpy(buffer.str());
  if (!array.ok())
    return absl::Status(array.status().code(), absl::StrCat(path, ": ", array.status().message()));
  return array;
}

}  // namespace embert::sim
