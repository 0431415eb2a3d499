#include "service/serve_config.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "embert/rpc/log_format.h"
#include "embert/sim/render/gl_context.h"

namespace embert::sim_worker {
namespace {

using C = ServeConfig;

const std::vector<ServeConfigKey>& Keys() {
  static const std::vector<ServeConfigKey> keys = rpc::DaemonConfigKeys<C>({
      {"render_threads", &C::render_threads, 1, kMaxRenderThreads,
       "render threads, each with its own EGL context"},
      {"max_episodes", &C::max_episodes, 1, kMaxEpisodesLimit, "episodes open at once"},
      {"idle_timeout_s", &C::idle_timeout_s, 1, kMaxIdleTimeoutS,
       "seconds without a call before an episode is dropped (default and maximum)"},
      {"alfred", &C::alfred, 0, 0,
       "ALFRED root (json_2.1.0/, layouts/); default: $EMBERT_ALFRED_DIR, else data/alfred"},
      // --egl as render, replay and datagen name it
      {"platform", &C::platform, 0, 0, "EGL platform: auto, surfaceless or device", "--egl"},
      {"asset_dir", &C::asset_dir, 0, 0,
       "class meshes (default: $EMBERT_ASSET_DIR, else the build's assets)"},
      {"state_dir", &C::state_dir, 0, 0,
       "folder where episodes are kept across restarts and crashes (rebuilt by replay)"},
      {"durability", &C::durability, 0, 0,
       "step (fdatasync each action before answering) or interval (the kernel syncs)"},
      {"tenant_max_episodes", &C::tenant_max_episodes, 0, kMaxEpisodesLimit,
       "most episodes one tenant holds (0: max_episodes)"},
  });
  return keys;
}

}  // namespace

std::span<const ServeConfigKey> ServeConfigKeys() { return Keys(); }

absl::StatusOr<SimServerConfig> ServeConfig::ToServerConfig() const {
  absl::StatusOr<sim::render::EglPlatform> p = sim::render::ParseEglPlatform(platform);
  if (!p.ok()) return absl::InvalidArgumentError(absl::StrCat("config: platform: ", p.status().message()));
  SimServerConfig c;
  static_cast<rpc::ServeSettings&>(c) = Serving();
  c.render_threads = render_threads;
  c.service.max_episodes = max_episodes;
  c.service.idle_timeout_s = idle_timeout_s;
  c.service.alfred_root = alfred;
  c.service.tenant_max_episodes = tenant_max_episodes;
  c.service.state_dir = state_dir;
  c.renderer.platform = *p;
  c.renderer.asset_dir = asset_dir;
  c.durability = durability;
  return c;
}

absl::Status ServeConfig::Validate() const {
  if (absl::Status s = rpc::CheckConfigRanges<ServeConfig>(*this, Keys()); !s.ok()) return s;
  if (absl::Status s = DaemonConfig::Validate(); !s.ok()) return s;
  absl::StatusOr<SimServerConfig> c = ToServerConfig();
  if (!c.ok()) return c.status();
  if (absl::Status s = c->Validate(); !s.ok())
    return absl::InvalidArgumentError(absl::StrCat("config: ", s.message()));
  return absl::OkStatus();
}

absl::StatusOr<ServeConfig> ParseServeConfigJson(const std::string& text, const ServeConfig& base) {
  return rpc::ParseConfigJson<ServeConfig>(text, Keys(), base);
}

std::string ServeConfigToJson(const ServeConfig& config) {
  return rpc::ConfigToJson<ServeConfig>(config, Keys());
}

std::string DefaultAlfredDir() {
  const char* env = std::getenv("EMBERT_ALFRED_DIR");
  return env != nullptr && *env != '\0' ? env : "data/alfred";
}

void AddServeFlags(CLI::App& cmd, ServeFlags* f) {
  cmd.add_option("--config", f->config_file, "JSON config file (keys as the flags, with _)");
  cmd.add_option("--ready-file", f->ready_file, "written with the bound addresses once serving");
  rpc::AddConfigFlags(cmd, ServeConfigKeys(), &f->parsed);
}

absl::StatusOr<ServeConfig> ResolveServeConfig(const ServeFlags& f) {
  absl::StatusOr<ServeConfig> config = rpc::MergeConfigFlags(f.config_file, ServeConfigKeys(), f.parsed);
  if (!config.ok()) return config.status();
  if (config->alfred.empty()) config->alfred = DefaultAlfredDir();
  if (absl::Status s = config->Validate(); !s.ok()) return s;
  return config;
}

}  // namespace embert::sim_worker
