// A daemon's settings as a table of keys over a plain struct C: each key is
// a JSON name, the member it sets, the range of an integer and a help text.
// One table drives the JSON file parser, the range check, the dump and the
// command-line flags (config_flags.h), so the file and the flags cannot
// drift apart. Errors start with "config: " and name the key, the value and
// the limit. Header-only (templates); needs nlohmann_json.
#ifndef EMBERT_RPC_CONFIG_TABLE_H_
#define EMBERT_RPC_CONFIG_TABLE_H_

#include <cstdint>
#include <fstream>
#include <span>
#include <sstream>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace embert::rpc {

// One key of C. Integers (int, int64_t) must lie in [lo, hi].
template <typename C>
struct ConfigKey {
  using Field =
      std::variant<int C::*, int64_t C::*, bool C::*, std::string C::*, std::vector<std::string> C::*>;
  const char* name;
  Field field;
  int64_t lo = 0, hi = 0;
  const char* help = "";
  const char* alias = nullptr;  // another flag name, e.g. "--model"
};

// The key's value in `c` as JSON.
template <typename C>
nlohmann::json ConfigValue(const C& c, const ConfigKey<C>& key) {
  return std::visit([&](auto field) { return nlohmann::json(c.*field); }, key.field);
}

inline absl::Status ConfigTypeError(const char* key, const char* what, const nlohmann::json& v) {
  return absl::InvalidArgumentError(absl::StrCat("config: ", key, " must be ", what, ", got ", v.dump()));
}

inline absl::Status ConfigRangeError(const char* key, int64_t v, int64_t lo, int64_t hi) {
  return absl::InvalidArgumentError(
      absl::StrCat("config: ", key, " = ", v, " is outside [", lo, ", ", hi, "]"));
}

// Sets `key`'s member of *c from `v`; the type must match (an int member
// takes what fits in 32 bits; CheckConfigRanges checks the range).
template <typename C>
absl::Status SetConfigValue(const ConfigKey<C>& key, const nlohmann::json& v, C* c) {
  return std::visit(
      [&](auto field) -> absl::Status {
        using T = std::remove_reference_t<decltype(c->*field)>;
        if constexpr (std::is_same_v<T, bool>) {
          if (!v.is_boolean()) return ConfigTypeError(key.name, "true or false", v);
          c->*field = v.get<bool>();
        } else if constexpr (std::is_integral_v<T>) {
          if (!v.is_number_integer()) return ConfigTypeError(key.name, "an integer", v);
          const int64_t x = v.get<int64_t>();
          if (sizeof(T) < sizeof(int64_t) && (x < INT32_MIN || x > INT32_MAX)) {
            return ConfigRangeError(key.name, x, key.lo, key.hi);
          }
          c->*field = static_cast<T>(x);
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!v.is_string()) return ConfigTypeError(key.name, "a string", v);
          c->*field = v.get<std::string>();
        } else {
          if (!v.is_array()) return ConfigTypeError(key.name, "an array of strings", v);
          T out;
          for (const nlohmann::json& a : v) {
            if (!a.is_string()) return ConfigTypeError(key.name, "an array of strings", v);
            out.push_back(a.get<std::string>());
          }
          c->*field = std::move(out);
        }
        return absl::OkStatus();
      },
      key.field);
}

// The first integer key of `c` outside its range.
template <typename C>
absl::Status CheckConfigRanges(const C& c, std::span<const ConfigKey<C>> keys) {
  for (const ConfigKey<C>& k : keys) {
    const nlohmann::json v = ConfigValue(c, k);
    if (v.is_number_integer() && (v.get<int64_t>() < k.lo || v.get<int64_t>() > k.hi)) {
      return ConfigRangeError(k.name, v.get<int64_t>(), k.lo, k.hi);
    }
  }
  return absl::OkStatus();
}

// A JSON object of keys on top of `base`; unknown keys and wrong types are
// refused (ranges are the caller's Validate()).
template <typename C>
absl::StatusOr<C> ParseConfigJson(const std::string& text, std::span<const ConfigKey<C>> keys,
                                  const C& base) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("config: not valid JSON");
  if (!j.is_object()) return absl::InvalidArgumentError("config: top level must be an object");
  C c = base;
  for (const auto& [name, value] : j.items()) {
    const ConfigKey<C>* key = nullptr;
    for (const ConfigKey<C>& k : keys) {
      if (name == k.name) key = &k;
    }
    if (key == nullptr) return absl::InvalidArgumentError(absl::StrCat("config: unknown key '", name, "'"));
    if (absl::Status s = SetConfigValue(*key, value, &c); !s.ok()) return s;
  }
  return c;
}

// Reads `path` and parses it as above; errors start with the path.
template <typename C>
absl::StatusOr<C> LoadConfigFile(const std::string& path, std::span<const ConfigKey<C>> keys, const C& base) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("config: cannot open '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<C> c = ParseConfigJson(ss.str(), keys, base);
  if (!c.ok()) return absl::Status(c.status().code(), absl::StrCat(path, ": ", c.status().message()));
  return c;
}

// Every key of `c` as an indented JSON object (what ParseConfigJson takes).
template <typename C>
std::string ConfigToJson(const C& c, std::span<const ConfigKey<C>> keys) {
  nlohmann::json j = nlohmann::json::object();
  for (const ConfigKey<C>& k : keys) j[k.name] = ConfigValue(c, k);
  return j.dump(2);
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_CONFIG_TABLE_H_
