// How an error message of either daemon shows a string field of a request:
// quoted, at most kQuotedValueBytes of it, bytes that are not printable ASCII
// escaped, and the full length when it was cut, so that an error never echoes
// a megabyte-long or NUL-laden value whole.
//
//   QuotedValue("nope")                    -> "nope"
//   QuotedValue(std::string("a\0b", 3))    -> "a\x00b"
//   QuotedValue(std::string(1 << 20, 'a')) -> "aaaa (64 in all) aaaa..." (1048576 bytes)
#ifndef EMBERT_RPC_QUOTED_VALUE_H_
#define EMBERT_RPC_QUOTED_VALUE_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace embert::rpc {

inline constexpr size_t kQuotedValueBytes = 64;

// `value` in double quotes: its first kQuotedValueBytes bytes, with '"', '\\',
// \n, \r and \t escaped C-style and every other byte outside 0x20..0x7e as
// \xHH; when longer, `..." (N bytes)` follows the cut instead of the closing
// quote.
std::string QuotedValue(std::string_view value);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_QUOTED_VALUE_H_
