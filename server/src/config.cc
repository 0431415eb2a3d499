#include "embert/server/config.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/policy/options.h"
#include "nlohmann/json.hpp"

namespace embert::server {
namespace {

using json = nlohmann::json;

absl::Status OutOfRange(const char* key, int64_t value, int64_t lo, int64_t hi) {
  return absl::InvalidArgumentError(
      absl::StrCat("config: ", key, " = ", value, " is outside [", lo, ", ", hi, "]"));
}

template <typename T>
absl::Status CheckRange(const char* key, T value, int64_t lo, int64_t hi) {
  if (static_cast<int64_t>(value) < lo || static_cast<int64_t>(value) > hi) {
    return OutOfRange(key, static_cast<int64_t>(value), lo, hi);
  }
  return absl::OkStatus();
}

absl::Status ReadInteger(const json& v, const char* key, int64_t* out) {
  if (!v.is_number_integer()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", key, " must be an integer, got ", v.dump()));
  }
  *out = v.get<int64_t>();
  return absl::OkStatus();
}

absl::Status ReadBool(const json& v, const char* key, bool* out) {
  if (!v.is_boolean()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", key, " must be true or false, got ", v.dump()));
  }
  *out = v.get<bool>();
  return absl::OkStatus();
}

absl::Status ReadString(const json& v, const char* key, std::string* out) {
  if (!v.is_string()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", key, " must be a string, got ", v.dump()));
  }
  *out = v.get<std::string>();
  return absl::OkStatus();
}

// one setter per key; integers are range-checked later by Validate()
using Setter = std::function<absl::Status(const json&, ServerConfig*)>;

template <typename T>
Setter IntSetter(const char* key, T ServerConfig::*field) {
  return [key, field](const json& v, ServerConfig* c) {
    int64_t x = 0;
    if (absl::Status s = ReadInteger(v, key, &x); !s.ok()) return s;
    if constexpr (sizeof(T) < sizeof(int64_t)) {
      if (x < INT32_MIN || x > INT32_MAX) return OutOfRange(key, x, INT32_MIN, INT32_MAX);
    }
    c->*field = static_cast<T>(x);
    return absl::OkStatus();
  };
}

Setter BoolSetter(const char* key, bool ServerConfig::*field) {
  return [key, field](const json& v, ServerConfig* c) { return ReadBool(v, key, &(c->*field)); };
}

Setter StringSetter(const char* key, std::string ServerConfig::*field) {
  return [key, field](const json& v, ServerConfig* c) { return ReadString(v, key, &(c->*field)); };
}

Setter StringListSetter(const char* key, std::vector<std::string> ServerConfig::*field) {
  return [key, field](const json& v, ServerConfig* c) {
    if (!v.is_array()) {
      return absl::InvalidArgumentError(absl::StrCat("config: ", key, " must be an array of strings"));
    }
    std::vector<std::string> out;
    for (const json& a : v) {
      std::string s;
      if (absl::Status st = ReadString(a, key, &s); !st.ok()) return st;
      out.push_back(std::move(s));
    }
    c->*field = std::move(out);
    return absl::OkStatus();
  };
}

const std::vector<std::pair<std::string, Setter>>& Setters() {
  static const auto* setters = new std::vector<std::pair<std::string, Setter>>{
      {"listen", StringListSetter("listen", &ServerConfig::listen)},
      {"model_dir", StringSetter("model_dir", &ServerConfig::model_dir)},
      {"threads", IntSetter("threads", &ServerConfig::threads)},
      {"max_batch", IntSetter("max_batch", &ServerConfig::max_batch)},
      {"max_queue_delay_us", IntSetter("max_queue_delay_us", &ServerConfig::max_queue_delay_us)},
      {"batch_workers", IntSetter("batch_workers", &ServerConfig::batch_workers)},
      {"max_sessions", IntSetter("max_sessions", &ServerConfig::max_sessions)},
      {"max_session_bytes", IntSetter("max_session_bytes", &ServerConfig::max_session_bytes)},
      {"idle_timeout_s", IntSetter("idle_timeout_s", &ServerConfig::idle_timeout_s)},
      {"max_message_bytes", IntSetter("max_message_bytes", &ServerConfig::max_message_bytes)},
      {"max_goal_chars", IntSetter("max_goal_chars", &ServerConfig::max_goal_chars)},
      {"max_instructions", IntSetter("max_instructions", &ServerConfig::max_instructions)},
      {"max_instruction_chars", IntSetter("max_instruction_chars", &ServerConfig::max_instruction_chars)},
      {"shutdown_grace_s", IntSetter("shutdown_grace_s", &ServerConfig::shutdown_grace_s)},
      {"policy", StringSetter("policy", &ServerConfig::policy)},
      {"policy_options", StringListSetter("policy_options", &ServerConfig::policy_options)},
      {"policies", StringListSetter("policies", &ServerConfig::policies)},
      {"policy_overrides", BoolSetter("policy_overrides", &ServerConfig::policy_overrides)},
      {"log_level", StringSetter("log_level", &ServerConfig::log_level)},
  };
  return *setters;
}

}  // namespace

absl::Status ServerConfig::Validate() const {
  if (listen.empty()) return absl::InvalidArgumentError("config: listen needs at least one address");
  for (const std::string& a : listen) {
    bool unix_socket = a.rfind("unix:", 0) == 0;
    if (unix_socket ? a.size() <= 5 : a.find(':') == std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat(
          "config: listen address '", a, "' is neither host:port nor unix:/path"));
    }
  }
  if (model_dir.empty()) {
    return absl::InvalidArgumentError(
        "config: model_dir is required (no --model given, EMBERT_MODEL_DIR unset and no shipped "
        "models/embert-small found)");
  }
  if (auto s = CheckRange("threads", threads, 0, 1024); !s.ok()) return s;
  if (auto s = CheckRange("max_batch", max_batch, 1, 256); !s.ok()) return s;
  if (auto s = CheckRange("max_queue_delay_us", max_queue_delay_us, 0, 1000000); !s.ok()) return s;
  if (auto s = CheckRange("batch_workers", batch_workers, 1, 64); !s.ok()) return s;
  if (auto s = CheckRange("max_sessions", max_sessions, 1, 1 << 20); !s.ok()) return s;
  if (auto s = CheckRange("max_session_bytes", max_session_bytes, 1 << 20, int64_t{1} << 42);
      !s.ok()) {
    return s;
  }
  if (auto s = CheckRange("idle_timeout_s", idle_timeout_s, 1, 7 * 24 * 3600); !s.ok()) return s;
  if (auto s = CheckRange("max_message_bytes", max_message_bytes, 4096, int64_t{1} << 30);
      !s.ok()) {
    return s;
  }
  if (auto s = CheckRange("max_goal_chars", max_goal_chars, 1, 1 << 20); !s.ok()) return s;
  if (auto s = CheckRange("max_instructions", max_instructions, 1, 4096); !s.ok()) return s;
  if (auto s = CheckRange("max_instruction_chars", max_instruction_chars, 1, 1 << 20); !s.ok()) {
    return s;
  }
  if (auto s = CheckRange("shutdown_grace_s", shutdown_grace_s, 0, 3600); !s.ok()) return s;
  if (absl::StatusOr<policy::PolicyOptions> p = policy::ResolveOptions(policy, PolicyOptionMap()); !p.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: policy: ", p.status().message()));
  }
  for (const std::string& o : policy_options) {
    if (o.find('=') == std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat("config: policy_options entry '", o, "' is not KEY=VALUE"));
    }
  }
  for (const std::string& p : policies) {
    if (absl::StatusOr<policy::PolicyOptions> o = policy::Preset(p); !o.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("config: policies: ", o.status().message()));
    }
  }
  if (std::find(policies.begin(), policies.end(), policy) == policies.end()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: policy '", policy, "' is not among policies (", absl::StrJoin(policies, ", "), ")"));
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  bool known = false;
  for (const char* l : kLevels) known = known || log_level == l;
  if (!known) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config: log_level '", log_level, "' is not one of trace|debug|info|warn|error|critical|off"));
  }
  return absl::OkStatus();
}

std::map<std::string, std::string> ServerConfig::PolicyOptionMap() const {
  std::map<std::string, std::string> m;
  for (const std::string& o : policy_options) {
    const size_t eq = o.find('=');
    if (eq != std::string::npos) m[o.substr(0, eq)] = o.substr(eq + 1);
  }
  return m;
}

absl::StatusOr<ServerConfig> ParseServerConfigJson(const std::string& text,
                                                   const ServerConfig& base) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("config: not valid JSON");
  if (!j.is_object()) return absl::InvalidArgumentError("config: top level must be an object");
  ServerConfig c = base;
  for (const auto& [key, value] : j.items()) {
    const Setter* setter = nullptr;
    for (const auto& [k, s] : Setters()) {
      if (k == key) setter = &s;
    }
    if (setter == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat("config: unknown key '", key, "'"));
    }
    if (absl::Status s = (*setter)(value, &c); !s.ok()) return s;
  }
  return c;
}

absl::StatusOr<ServerConfig> LoadServerConfigFile(const std::string& path,
                                                  const ServerConfig& base) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("config: cannot open '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<ServerConfig> c = ParseServerConfigJson(ss.str(), base);
  if (!c.ok()) {
    return absl::Status(c.status().code(),
                        absl::StrCat(path, ": ", std::string(c.status().message())));
  }
  return c;
}

std::string ServerConfigToJson(const ServerConfig& c) {
  json j = {{"listen", c.listen},
            {"model_dir", c.model_dir},
            {"threads", c.threads},
            {"max_batch", c.max_batch},
            {"max_queue_delay_us", c.max_queue_delay_us},
            {"batch_workers", c.batch_workers},
            {"max_sessions", c.max_sessions},
            {"max_session_bytes", c.max_session_bytes},
            {"idle_timeout_s", c.idle_timeout_s},
            {"max_message_bytes", c.max_message_bytes},
            {"max_goal_chars", c.max_goal_chars},
            {"max_instructions", c.max_instructions},
            {"max_instruction_chars", c.max_instruction_chars},
            {"shutdown_grace_s", c.shutdown_grace_s},
            {"policy", c.policy},
            {"policy_options", c.policy_options},
            {"policies", c.policies},
            {"policy_overrides", c.policy_overrides},
            {"log_level", c.log_level}};
  return j.dump(2);
}

}  // namespace embert::server
