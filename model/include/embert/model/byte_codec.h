// A little-endian byte writer and a bounds-checked reader for serialised state
// (model::Session::Serialize, policy::PolicyState::Serialize). Vectors are a
// u32 count and the items, strings a u32 length and the bytes.
#ifndef EMBERT_MODEL_BYTE_CODEC_H_
#define EMBERT_MODEL_BYTE_CODEC_H_

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace embert::model {

class ByteWriter {
 public:
  template <typename T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <typename T>
  void PutVec(const std::vector<T>& v) {
    Put(static_cast<uint32_t>(v.size()));
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void PutStr(std::string_view s) {
    Put(static_cast<uint32_t>(s.size()));
    out_.append(s);
  }
  std::string& out() { return out_; }

 private:
  std::string out_;
};

// Every Get returns false, and reads nothing more, once the input runs out or
// a count passes its bound.
class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  template <typename T>
  bool Get(T* v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (in_.size() - pos_ < sizeof(T)) return false;
    std::memcpy(v, in_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetBool(bool* v) {
    uint8_t b = 0;
    if (!Get(&b) || b > 1) return false;
    *v = b != 0;
    return true;
  }
  template <typename T>
  bool GetVec(std::vector<T>* v, size_t max) {
    uint32_t n = 0;
    if (!Get(&n) || n > max || (in_.size() - pos_) / sizeof(T) < n) return false;
    v->resize(n);
    if (n > 0) std::memcpy(v->data(), in_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  bool GetStr(std::string* s, size_t max) {
    uint32_t n = 0;
    if (!Get(&n) || n > max || in_.size() - pos_ < n) return false;
    s->assign(in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool done() const { return pos_ == in_.size(); }

 private:
  std::string_view in_;
  size_t pos_ = 0;
};

}  // namespace embert::model

#endif  // EMBERT_MODEL_BYTE_CODEC_H_
