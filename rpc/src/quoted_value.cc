#include "embert/rpc/quoted_value.h"

#include <algorithm>

namespace embert::rpc {

std::string QuotedValue(std::string_view value) {
  static const char kHex[] = "0123456789abcdef";
  const size_t shown = std::min(value.size(), kQuotedValueBytes);
  std::string out = "\"";
  out.reserve(shown + 32);
  for (size_t i = 0; i < shown; ++i) {
    const unsigned char c = static_cast<unsigned char>(value[i]);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c >= 0x20 && c < 0x7f) {
          out += static_cast<char>(c);
        } else {
          out += "\\x";
          out += kHex[c >> 4];
          out += kHex[c & 15];
        }
    }
  }
  if (shown == value.size()) return out + "\"";
  return out + "...\" (" + std::to_string(value.size()) + " bytes)";
}

}  // namespace embert::rpc
