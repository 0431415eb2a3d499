// `embert-sim serve`'s configuration, as embertd's: defaults, then a JSON
// file (--config FILE, keys are the flags' names with '_'), then the flags
// given on the command line. Unknown keys, wrong types and out-of-range
// values are refused with a message naming the key, the value and the limit.
#ifndef EMBERT_SIM_WORKER_SERVICE_SERVE_CONFIG_H_
#define EMBERT_SIM_WORKER_SERVICE_SERVE_CONFIG_H_

#include <span>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/rpc/config_flags.h"
#include "embert/rpc/config_table.h"
#include "service/sim_server.h"

namespace embert::sim_worker {

// Every setting of `embert-sim serve`, with its default. JSON keys are the field names.
struct ServeConfig {
  std::vector<std::string> listen = {"127.0.0.1:50061"};  // the client's default sim address
  int render_threads = 1;
  int max_episodes = 64;
  int idle_timeout_s = 600;
  std::string alfred;  // "": DefaultAlfredDir() (ResolveServeConfig)
  std::string platform = "auto";
  std::string asset_dir;  // "": the build's assets or $EMBERT_ASSET_DIR
  std::string log_level = "info";
  std::string log_format = "logfmt";  // logfmt or json (embert/rpc/log_format.h)
  int shutdown_grace_s = 10;
  std::string tls_cert, tls_key, tls_client_ca, unix_socket_group, auth_tokens_file;
  std::string state_dir;
  std::string durability = "step";
  int tenant_max_episodes = 0;
  std::string metrics_listen;  // "" = off

  // Checks every key (ranges, log_level, platform, then the server's own
  // checks); errors start with "config: " and name the key.
  absl::Status Validate() const;
  // The server's configuration; the platform's error for an unknown platform.
  absl::StatusOr<SimServerConfig> ToServerConfig() const;
};

using ServeConfigKey = rpc::ConfigKey<ServeConfig>;
// The one list of the keys: the JSON parser, Validate(), the dump and the flags read it.
std::span<const ServeConfigKey> ServeConfigKeys();

// A JSON object of ServeConfig keys on top of `base`.
absl::StatusOr<ServeConfig> ParseServeConfigJson(const std::string& text, const ServeConfig& base = {});
// The config as a JSON object (what ParseServeConfigJson accepts).
std::string ServeConfigToJson(const ServeConfig& config);

// $EMBERT_ALFRED_DIR if set, else "data/alfred".
std::string DefaultAlfredDir();

struct ServeFlags {
  std::string config_file;
  std::string ready_file;  // written with the bound addresses once serving
  rpc::ConfigFlagValues<ServeConfig> parsed;
};

// Registers --config, --ready-file and one flag per key on `cmd`; `flags`
// must outlive parsing.
void AddServeFlags(CLI::App& cmd, ServeFlags* flags);

// Defaults, then the --config file, then the flags given; an empty alfred
// becomes DefaultAlfredDir(); validated.
absl::StatusOr<ServeConfig> ResolveServeConfig(const ServeFlags& flags);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_SERVE_CONFIG_H_
