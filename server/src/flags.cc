#include "embert/server/flags.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"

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

// the flag of a config key: --max-batch for max_batch, with its alias
std::string FlagName(const ServerConfigKey& k) {
  std::string name = std::string("--") + k.name;
  std::replace(name.begin(), name.end(), '_', '-');
  return k.alias != nullptr ? name + "," + k.alias : name;
}

}  // namespace

void AddServerFlags(CLI::App& app, ServerFlags* f) {
  const ServerConfig d;
  app.add_option("--config", f->config_file, "JSON config file (keys as the flags, with _)");
  app.add_option("--ready-file", f->ready_file,
                 "write the bound addresses to this file once serving");
  for (const ServerConfigKey& k : ServerConfigKeys()) {
    std::visit(
        [&](auto field) {
          const std::string shown = ServerConfigValue(d, k);
          CLI::Option* opt = app.add_option(
              FlagName(k), f->values.*field,
              absl::StrCat(k.help, shown == "\"\"" || shown == "[]" ? "" : " (default " + shown + ")"));
          f->overrides.emplace_back(
              opt, [field](const ServerConfig& from, ServerConfig* to) { to->*field = from.*field; });
        },
        k.field);
  }
}

absl::StatusOr<ServerConfig> ResolveServerConfig(const ServerFlags& f) {
  ServerConfig config;
  if (!f.config_file.empty()) {
    absl::StatusOr<ServerConfig> c = LoadServerConfigFile(f.config_file);
    if (!c.ok()) return c.status();
    config = *std::move(c);
  }
  for (const auto& [opt, copy] : f.overrides) {
    if (opt->count() > 0) copy(f.values, &config);
  }
  if (config.model_dir.empty()) config.model_dir = DefaultModelDir();
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  return config;
}

std::string DefaultModelDir() {
  if (const char* env = std::getenv("EMBERT_MODEL_DIR"); env != nullptr && *env != '\0') return env;
  const std::filesystem::path bin = ExecutableDir();
  if (bin.empty()) return "";
  // installed (<prefix>/bin/embertd, <prefix>/share/embert/models) or the build tree
  // (<root>/<build>/bin/embertd beside <root>/models)
  for (const std::filesystem::path& dir :
       {bin / ".." / "share" / "embert" / "models" / kDefaultModelName,
        bin / ".." / ".." / "models" / kDefaultModelName}) {
    if (IsModelFolder(dir)) return dir.lexically_normal().string();
  }
  return "";
}

}  // namespace embert::server
