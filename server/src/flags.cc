#include "embert/server/flags.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace embert::server {
namespace {

// The directory of the running executable ("" if /proc/self/exe cannot be read).
std::filesystem::path ExecutableDir() {
  std::error_code ec;
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

bool IsModelFolder(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::is_regular_file(dir / "config.json", ec);
}

}  // namespace

void AddServerFlags(CLI::App& app, ServerFlags* f) {
  app.add_option("--config", f->config_file, "JSON config file (keys as the flags, with _)");
  app.add_option("--ready-file", f->ready_file, "write the bound addresses to this file once serving");
  rpc::AddConfigFlags(app, ServerConfigKeys(), &f->parsed);
}

absl::StatusOr<ServerConfig> ResolveServerConfig(const ServerFlags& f) {
  absl::StatusOr<ServerConfig> config = rpc::MergeConfigFlags(f.config_file, ServerConfigKeys(), f.parsed);
  if (!config.ok()) return config.status();
  if (config->model_dir.empty()) config->model_dir = DefaultModelDir();
  if (absl::Status s = config->Validate(); !s.ok()) return s;
  return config;
}

std::string DefaultModelDir() {
  if (const char* env = std::getenv("EMBERT_MODEL_DIR"); env != nullptr && *env != '\0') return env;
  const std::filesystem::path bin = ExecutableDir();
  if (bin.empty()) return "";
  // installed (<prefix>/bin/embertd, <prefix>/share/embert/models) or the build tree
  // (<root>/<build>/bin/embertd beside <root>/models)
  for (const std::filesystem::path& dir : {bin / ".." / "share" / "embert" / "models" / kDefaultModelName,
                                           bin / ".." / ".." / "models" / kDefaultModelName}) {
    if (IsModelFolder(dir)) return dir.lexically_normal().string();
  }
  return "";
}

}  // namespace embert::server
