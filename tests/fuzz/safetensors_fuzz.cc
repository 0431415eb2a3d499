// Fuzz target for the safetensors reader (model/safetensors.h): every tensor
// of an accepted file lies inside it and converts to float whole.
#include <cmath>

#include "embert/model/safetensors.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto f = embert::model::SafetensorsFile::FromBytes(std::string(reinterpret_cast<const char*>(data), size));
  if (!f.ok()) return 0;
  std::vector<float> out;
  for (const embert::model::TensorInfo& t : (*f)->tensors()) {
    FUZZ_CHECK(t.begin <= t.end && t.end <= size, "tensor %s spans [%llu, %llu) of %zu bytes", t.name.c_str(),
               static_cast<unsigned long long>(t.begin), static_cast<unsigned long long>(t.end), size);
    FUZZ_CHECK(static_cast<uint64_t>(t.numel()) * embert::model::DTypeSize(t.dtype) == t.end - t.begin,
               "tensor %s: %lld elements in %llu bytes", t.name.c_str(), static_cast<long long>(t.numel()),
               static_cast<unsigned long long>(t.end - t.begin));
    out.resize(static_cast<size_t>(t.numel()));
    embert::model::SafetensorsFile::ToFloat(t, out);
    FUZZ_CHECK((*f)->Find(t.name) == &t, "tensor %s is not found by its name", t.name.c_str());
  }
  return 0;
}
