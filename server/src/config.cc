#include "embert/server/config.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/model/model.h"
#include "embert/policy/options.h"
#include "embert/rpc/log_format.h"
#include "embert/rpc/metrics_endpoint.h"

namespace embert::server {
namespace {

using C = ServerConfig;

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
    {"log_format", &C::log_format, 0, 0, "logfmt (key=value) or json (one object a line)"},
    {"tls_cert", &C::tls_cert, 0, 0, "PEM certificate chain: TLS on every TCP address (with tls_key)"},
    {"tls_key", &C::tls_key, 0, 0, "PEM private key of tls_cert"},
    {"tls_client_ca", &C::tls_client_ca, 0, 0,
     "PEM CA: clients must present a certificate it signed (mutual TLS)"},
    {"unix_socket_group", &C::unix_socket_group, 0, 0, "group of the Unix sockets (created with mode 0660)"},
    {"auth_tokens_file", &C::auth_tokens_file, 0, 0,
     "tenants, one `NAME SHA256HEX` a line: calls need `authorization: Bearer TOKEN`; re-read on SIGHUP"},
    {"tenant_max_sessions", &C::tenant_max_sessions, 0, 1 << 20,
     "most open sessions of one tenant (0: max_sessions)"},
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

}  // namespace

std::span<const ServerConfigKey> ServerConfigKeys() { return kKeys; }

std::string ServerConfigValue(const ServerConfig& config, const ServerConfigKey& key) {
  return rpc::ConfigValue(config, key).dump();
}

absl::Status ServerConfig::Validate() const {
  if (absl::Status s = rpc::CheckConfigRanges<ServerConfig>(*this, kKeys); !s.ok()) return s;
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
  if (absl::Status s = Security().Validate(); !s.ok())
    return absl::InvalidArgumentError(absl::StrCat("config: ", s.message()));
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
  if (absl::StatusOr<rpc::LogFormat> f = rpc::ParseLogFormat("log_format", log_format); !f.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: ", f.status().message()));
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
  return rpc::ParseConfigJson<ServerConfig>(text, kKeys, base);
}

absl::StatusOr<ServerConfig> LoadServerConfigFile(const std::string& path, const ServerConfig& base) {
  return rpc::LoadConfigFile<ServerConfig>(path, kKeys, base);
}

std::string ServerConfigToJson(const ServerConfig& c) { return rpc::ConfigToJson<ServerConfig>(c, kKeys); }

}  // namespace embert::server
