// embertd's configuration: a JSON file and command-line flags (flags win).
#ifndef EMBERT_SERVER_CONFIG_H_
#define EMBERT_SERVER_CONFIG_H_

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/rpc/config_table.h"
#include "embert/rpc/server_support.h"

namespace embert::server {

// Every setting of embertd, with its default. JSON keys are the field names.
struct ServerConfig {
  std::vector<std::string> listen = {"127.0.0.1:50051"};  // "host:port" or "unix:/path"
  std::string model_dir;                                  // required
  std::string weights = "fp32";   // how the linear layers compute: fp32 | int8 (model::WeightMode)
  int threads = 0;                // matrix-product threads; 0 = the machine's cores
  int max_batch = 8;              // network steps gathered into one StepBatch
  int max_queue_delay_us = 2000;  // how long the first queued step waits for others
  int batch_workers = 1;          // threads running batches
  int max_sessions = 1024;
  int64_t max_session_bytes = int64_t{16} << 30;  // total over all open sessions
  int idle_timeout_s = 600;
  int64_t max_message_bytes = int64_t{8} << 20;  // largest request accepted
  int max_goal_chars = 2000;
  int max_instructions = 64;
  int max_instruction_chars = 2000;
  int shutdown_grace_s = 30;  // in-flight calls get this long after SIGTERM
  // The policy preset of a session that names none (embert/policy:
  // "embert", "guided", "network"), with `policy_options` ("KEY=VALUE", the
  // keys of policy::OptionKeys) applied to it.
  std::string policy = "embert";
  std::vector<std::string> policy_options;
  // The presets a session may ask for (SessionOptions.policy); `policy` among them.
  std::vector<std::string> policies = {"embert", "guided", "network"};
  // Whether a session may override rules and options (SessionOptions.policy_options).
  bool policy_overrides = true;
  std::string log_level = "info";
  std::string log_format = "logfmt";  // logfmt or json (embert/rpc/log_format.h)
  // Security (docs/operations.md, Security): TLS on TCP addresses, the Unix
  // sockets' group, and tenants with tokens and their own limits.
  std::string tls_cert, tls_key, tls_client_ca;
  std::string unix_socket_group;
  std::string auth_tokens_file;
  int tenant_max_sessions = 0;           // 0: max_sessions
  int64_t tenant_max_session_bytes = 0;  // 0: max_session_bytes
  // Durable sessions (docs/operations.md): a log per session under
  // state_dir/sessions ("" keeps sessions in memory only), synced before every
  // answer ("step") or every durability_interval_ms ("interval").
  std::string state_dir;
  std::string durability = "step";
  int durability_interval_ms = 100;
  // "HOST:PORT" serving Prometheus metrics at GET /metrics (port 0 picks one); "" = off
  std::string metrics_listen;

  // Checks every field; the error names the key, the value and the limit.
  absl::Status Validate() const;
  // policy_options as a map (KEY=VALUE split at the first '='); Validate() checks them.
  std::map<std::string, std::string> PolicyOptionMap() const;
  // The listeners' security (tokens: whether auth_tokens_file is set).
  rpc::ListenSecurity Security() const;
};

// Parses a JSON object whose keys are ServerConfig field names, on top of
// `base`. Unknown keys and wrongly typed or out-of-range values are refused.
absl::StatusOr<ServerConfig> ParseServerConfigJson(const std::string& text, const ServerConfig& base = {});

// Reads `path` and parses it as above.
absl::StatusOr<ServerConfig> LoadServerConfigFile(const std::string& path, const ServerConfig& base = {});

// The config as a JSON object (what ParseServerConfigJson accepts).
std::string ServerConfigToJson(const ServerConfig& config);

// One key of ServerConfig (rpc/config_table.h): its JSON name (the flag is
// "--" + name with '-' for '_'), the member, the range of an integer, and the
// help text. This table is the only list of the keys: the JSON parser,
// Validate(), the dump and the flags (flags.cc) all read it.
using ServerConfigKey = rpc::ConfigKey<ServerConfig>;
std::span<const ServerConfigKey> ServerConfigKeys();

// A key's value in `config` as JSON text ("8", "true", "\"embert\"", "[...]").
std::string ServerConfigValue(const ServerConfig& config, const ServerConfigKey& key);

}  // namespace embert::server

#endif  // EMBERT_SERVER_CONFIG_H_
