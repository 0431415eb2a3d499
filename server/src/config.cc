#include "embert/server/config.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/model/model.h"
#include "embert/policy/options.h"
#include "embert/rpc/metrics_endpoint.h"
#include "nlohmann/json.hpp"

namespace embert::server {
namespace {

using json = nlohmann::json;
using C = ServerConfig;

constexpr int64_t kInt32Max = INT32_MAX;

const ServerConfigKey kKeys[] = {
    {"listen", &C::listen, 0, 0, "address to serve on, host:port or unix:/path; repeatable"},
    {"model_dir", &C::model_dir, 0, 0,
     "model folder (config.json, model.safetensors, vocab.txt); default: $EMBERT_MODEL_DIR, else the shipped "
     "models/embert-small",
     "--model"},
    {"weights", &C::weights, 0, 0,
     "fp32 or int8: int8 runs the large linear layers on int8 weights, the folder's own or quantised at load "
     "(docs/operations.md, Weights)"},
    {"threads", &C::threads, 0, 1024, "matrix-product threads (0: all cores)"},
    {"max_batch", &C::max_batch, 1, 256, "most steps in one batch"},
    {"max_queue_delay_us", &C::max_queue_delay_us, 0, 1000000, "longest wait for a batch to fill, in us"},
    {"batch_workers", &C::batch_workers, 1, 64, "threads running batches"},
    {"max_sessions", &C::max_sessions, 1, 1 << 20, "most open sessions"},
    {"max_session_bytes", &C::max_session_bytes, 1 << 20, int64_t{1} << 42,
     "most memory held by all sessions, in bytes"},
    {"idle_timeout_s", &C::idle_timeout_s, 1, 7 * 24 * 3600, "idle seconds after which a session is dropped"},
    {"max_message_bytes", &C::max_message_bytes, 4096, int64_t{1} << 30, "largest request, in bytes"},
    {"max_goal_chars", &C::max_goal_chars, 1, 1 << 20, "longest goal, in bytes"},
    {"max_instructions", &C::max_instructions, 1, 4096, "most instructions per session"},
    {"max_instruction_chars", &C::max_instruction_chars, 1, 1 << 20, "longest instruction, in bytes"},
    {"shutdown_grace_s", &C::shutdown_grace_s, 0, 3600, "seconds in-flight calls get on SIGTERM/SIGINT"},
    {"policy", &C::policy, 0, 0,
     "the policy preset of a session that names none: embert (the paper's procedure), guided (every rule) or "
     "network (docs/api.md, Policies)"},
    {"policy_options", &C::policy_options, 0, 0,
     "KEY=VALUE on top of --policy, repeatable: a rule (loop_escape=on) or a rule's option "
     "(loop_escape.arrivals=3); docs/api.md, Policies",
     "--policy-option"},
    {"policies", &C::policies, 0, 0, "the presets a session may ask for"},
    {"policy_overrides", &C::policy_overrides, 0, 0, "true|false: sessions may override rules and options"},
    {"log_level", &C::log_level, 0, 0, "trace|debug|info|warn|error|critical|off"},
    {"tls_cert", &C::tls_cert, 0, 0, "PEM certificate chain: TLS on every TCP address (with tls_key)"},
    {"tls_key", &C::tls_key, 0, 0, "PEM private key of tls_cert"},
    {"tls_client_ca", &C::tls_client_ca, 0, 0, "PEM CA: clients must present a certificate it signed (mutual TLS)"},
    {"unix_socket_group", &C::unix_socket_group, 0, 0, "group of the Unix sockets (created with mode 0660)"},
    {"auth_tokens_file", &C::auth_tokens_file, 0, 0,
     "tenants, one `NAME SHA256HEX` a line: calls need `authorization: Bearer TOKEN`; re-read on SIGHUP"},
    {"tenant_max_sessions", &C::tenant_max_sessions, 0, 1 << 20, "most open sessions of one tenant (0: max_sessions)"},
    {"tenant_max_session_bytes", &C::tenant_max_session_bytes, 0, int64_t{1} << 42,
     "most session memory of one tenant, in bytes (0: max_session_bytes)"},
    {"state_dir", &C::state_dir, 0, 0,
     "folder where sessions are kept across restarts and crashes (empty: in memory only)"},
    {"durability", &C::durability, 0, 0,
     "step (fsync before each answer) or interval (written before the answer, fsync every "
     "durability_interval_ms)"},
    {"durability_interval_ms", &C::durability_interval_ms, 1, 60000, "fsync period of durability = interval"},
    {"metrics_listen", &C::metrics_listen, 0, 0,
     "HOST:PORT serving Prometheus metrics at GET /metrics (port 0 picks one); empty: off"},
};

absl::Status TypeError(const char* key, const char* what, const json& v) {
  return absl::InvalidArgumentError(absl::StrCat("config: ", key, " must be ", what, ", got ", v.dump()));
}

// Sets `key`'s member of *c from JSON value `v`; integers are range-checked by Validate().
absl::Status Set(const ServerConfigKey& key, const json& v, ServerConfig* c) {
  return std::visit(
      [&](auto field) -> absl::Status {
        using T = std::remove_reference_t<decltype(c->*field)>;
        if constexpr (std::is_same_v<T, bool>) {
          if (!v.is_boolean()) return TypeError(key.name, "true or false", v);
          c->*field = v.get<bool>();
        } else if constexpr (std::is_integral_v<T>) {
          if (!v.is_number_integer()) return TypeError(key.name, "an integer", v);
          const int64_t x = v.get<int64_t>();
          if (sizeof(T) < sizeof(int64_t) && (x < -kInt32Max - 1 || x > kInt32Max)) {
            return absl::InvalidArgumentError(
                absl::StrCat("config: ", key.name, " = ", x, " is outside [", key.lo, ", ", key.hi, "]"));
          }
          c->*field = static_cast<T>(x);
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!v.is_string()) return TypeError(key.name, "a string", v);
          c->*field = v.get<std::string>();
        } else {
          if (!v.is_array()) return TypeError(key.name, "an array of strings", v);
          T out;
          for (const json& a : v) {
            if (!a.is_string()) return TypeError(key.name, "an array of strings", v);
            out.push_back(a.get<std::string>());
          }
          c->*field = std::move(out);
        }
        return absl::OkStatus();
      },
      key.field);
}

json Get(const ServerConfig& c, const ServerConfigKey& key) {
  return std::visit([&](auto field) { return json(c.*field); }, key.field);
}

}  // namespace

std::span<const ServerConfigKey> ServerConfigKeys() { return kKeys; }

std::string ServerConfigValue(const ServerConfig& config, const ServerConfigKey& key) {
  return Get(config, key).dump();
}

absl::Status ServerConfig::Validate() const {
  for (const ServerConfigKey& k : kKeys) {
    const json v = Get(*this, k);
    if (v.is_number_integer() && (v.get<int64_t>() < k.lo || v.get<int64_t>() > k.hi)) {
      return absl::InvalidArgumentError(
          absl::StrCat("config: ", k.name, " = ", v.get<int64_t>(), " is outside [", k.lo, ", ", k.hi, "]"));
    }
  }
  if (listen.empty()) return absl::InvalidArgumentError("config: listen needs at least one address");
  for (const std::string& a : listen) {
    bool unix_socket = a.rfind("unix:", 0) == 0;
    if (unix_socket ? a.size() <= 5 : a.find(':') == std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("config: listen address '", a, "' is neither host:port nor unix:/path"));
    }
  }
  if (model_dir.empty()) {
    return absl::InvalidArgumentError(
        "config: model_dir is required (no --model given, EMBERT_MODEL_DIR unset and no shipped "
        "models/embert-small found)");
  }
  for (const std::string& o : policy_options) {
    if (o.find('=') == std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("config: policy_options entry '", o, "' is not KEY=VALUE"));
    }
  }
  if (absl::StatusOr<policy::PolicyOptions> p = policy::ResolveOptions(policy, PolicyOptionMap()); !p.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: policy: ", p.status().message()));
  }
  for (const std::string& p : policies) {
    if (absl::StatusOr<policy::PolicyOptions> o = policy::Preset(p); !o.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("config: policies: ", o.status().message()));
    }
  }
  if (std::find(policies.begin(), policies.end(), policy) == policies.end()) {
    return absl::InvalidArgumentError(absl::StrCat("config: policy '", policy, "' is not among policies (",
                                                   absl::StrJoin(policies, ", "), ")"));
  }
  if (absl::Status s = Security().Validate(); !s.ok()) return absl::InvalidArgumentError(absl::StrCat("config: ", s.message()));
  if (absl::StatusOr<model::WeightMode> w = model::ParseWeightMode(weights); !w.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: ", w.status().message()));
  }
  if (durability != "step" && durability != "interval") {
    return absl::InvalidArgumentError(
        absl::StrCat("config: durability '", durability, "' is neither step nor interval"));
  }
  if (!metrics_listen.empty()) {
    if (absl::StatusOr<rpc::HostPort> a = rpc::ParseHostPort("metrics_listen", metrics_listen); !a.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("config: ", a.status().message()));
    }
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  if (std::none_of(std::begin(kLevels), std::end(kLevels), [&](const char* l) { return log_level == l; })) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config: log_level '", log_level, "' is not one of trace|debug|info|warn|error|critical|off"));
  }
  return absl::OkStatus();
}

rpc::ListenSecurity ServerConfig::Security() const {
  return {tls_cert, tls_key, tls_client_ca, unix_socket_group, !auth_tokens_file.empty()};
}

std::map<std::string, std::string> ServerConfig::PolicyOptionMap() const {
  std::map<std::string, std::string> m;
  for (const std::string& o : policy_options) {
    const size_t eq = o.find('=');
    if (eq != std::string::npos) m[o.substr(0, eq)] = o.substr(eq + 1);
  }
  return m;
}

absl::StatusOr<ServerConfig> ParseServerConfigJson(const std::string& text, const ServerConfig& base) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("config: not valid JSON");
  if (!j.is_object()) return absl::InvalidArgumentError("config: top level must be an object");
  ServerConfig c = base;
  for (const auto& [name, value] : j.items()) {
    const ServerConfigKey* key = nullptr;
    for (const ServerConfigKey& k : kKeys) {
      if (name == k.name) key = &k;
    }
    if (key == nullptr) return absl::InvalidArgumentError(absl::StrCat("config: unknown key '", name, "'"));
    if (absl::Status s = Set(*key, value, &c); !s.ok()) return s;
  }
  return c;
}

absl::StatusOr<ServerConfig> LoadServerConfigFile(const std::string& path, const ServerConfig& base) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("config: cannot open '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  absl::StatusOr<ServerConfig> c = ParseServerConfigJson(ss.str(), base);
  if (!c.ok()) {
    return absl::Status(c.status().code(), absl::StrCat(path, ": ", std::string(c.status().message())));
  }
  return c;
}

std::string ServerConfigToJson(const ServerConfig& c) {
  json j = json::object();
  for (const ServerConfigKey& k : kKeys) j[k.name] = Get(c, k);
  return j.dump(2);
}

}  // namespace embert::server
