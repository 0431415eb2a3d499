// embertd's command line: every ServerConfig field as a flag, plus --config
// (a JSON file) and --ready-file. Flags given on the command line override the
// file, which overrides the defaults.
#ifndef EMBERT_SERVER_FLAGS_H_
#define EMBERT_SERVER_FLAGS_H_

#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "embert/rpc/config_flags.h"
#include "embert/server/config.h"

namespace embert::server {

struct ServerFlags {
  std::string config_file;
  std::string ready_file;                      // written with the bound addresses once serving
  rpc::ConfigFlagValues<ServerConfig> parsed;  // what the key flags parsed into
};

// Registers the flags on `app`; `flags` must outlive parsing.
void AddServerFlags(CLI::App& app, ServerFlags* flags);

// Defaults, then the --config file, then the flags given; validated. An empty
// model_dir becomes DefaultModelDir().
absl::StatusOr<ServerConfig> ResolveServerConfig(const ServerFlags& flags);

// The model shipped with the project, used when no model folder is configured.
inline constexpr char kDefaultModelName[] = "embert-small";

// $EMBERT_MODEL_DIR if set, else the first of <exe dir>/../share/embert/models/embert-small
// (installed) and <exe dir>/../../models/embert-small (build tree) that holds a config.json;
// "" if none does.
std::string DefaultModelDir();

}  // namespace embert::server

#endif  // EMBERT_SERVER_FLAGS_H_
