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
#include "embert/rpc/daemon_config.h"
#include "service/sim_server.h"

namespace embert::sim_worker {

// Every setting of `embert-sim serve`, with its default. JSON keys are the field names.
// The keys both daemons have (listen, the security, log_level,
// shutdown_grace_s, durability, metrics_listen) are rpc::DaemonConfig's.
struct ServeConfig : rpc::DaemonConfig {
  ServeConfig() : DaemonConfig("127.0.0.1:50061", 10) {}  // the client's default sim address

  int render_threads = 1;
  int max_episodes = 64;
  int idle_timeout_s = 600;
  std::string alfred;  // "": DefaultAlfredDir() (ResolveServeConfig)
  std::string platform = "auto";
  std::string asset_dir;  // "": the build's assets or $EMBERT_ASSET_DIR
  std::string state_dir;
  int tenant_max_episodes = 0;

  // Checks every key (ranges, DaemonConfig's, platform, then the server's
  // own checks); errors start with "config: " and name the key.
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
