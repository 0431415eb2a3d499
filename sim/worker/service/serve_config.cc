#include "service/serve_config.h"

#include <algorithm>
#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "embert/rpc/log_format.h"
#include "embert/sim/render/gl_context.h"

namespace embert::sim_worker {
namespace {

using C = ServeConfig;

const ServeConfigKey kKeys[] = {
    {"listen", &C::listen, 0, 0, "address to serve on: unix:/path or host:port; repeatable"},
    {"render_threads", &C::render_threads, 1, kMaxRenderThreads,
     "render threads, each with its own EGL context"},
    {"max_episodes", &C::max_episodes, 1, kMaxEpisodesLimit, "episodes open at once"},
    {"idle_timeout_s", &C::idle_timeout_s, 1, kMaxIdleTimeoutS,
     "seconds without a call before an episode is dropped (default and maximum)"},
    {"alfred", &C::alfred, 0, 0,
     "ALFRED root (json_2.1.0/, layouts/); default: $EMBERT_ALFRED_DIR, else data/alfred"},
    {"platform", &C::platform, 0, 0, "EGL platform: auto, surfaceless or device"},
    {"asset_dir", &C::asset_dir, 0, 0, "class meshes (default: $EMBERT_ASSET_DIR, else the build's assets)"},
    {"log_level", &C::log_level, 0, 0, "trace|debug|info|warn|error|critical|off"},
    {"log_format", &C::log_format, 0, 0, "logfmt (key=value) or json (one object a line)"},
    {"shutdown_grace_s", &C::shutdown_grace_s, 0, 3600, "seconds in-flight calls may take after SIGTERM"},
    {"tls_cert", &C::tls_cert, 0, 0, "PEM certificate chain: TLS on every TCP address (with tls_key)"},
    {"tls_key", &C::tls_key, 0, 0, "PEM private key of tls_cert"},
    {"tls_client_ca", &C::tls_client_ca, 0, 0,
     "PEM CA: clients must present a certificate it signed (mutual TLS)"},
    {"unix_socket_group", &C::unix_socket_group, 0, 0, "group of the Unix sockets (created with mode 0660)"},
    {"auth_tokens_file", &C::auth_tokens_file, 0, 0,
     "tenants, one `NAME SHA256HEX` a line: calls need `authorization: Bearer TOKEN`; re-read on SIGHUP"},
    {"state_dir", &C::state_dir, 0, 0,
     "folder where episodes are kept across restarts and crashes (rebuilt by replay)"},
    {"durability", &C::durability, 0, 0,
     "step (fdatasync each action before answering) or interval (the kernel syncs)"},
    {"tenant_max_episodes", &C::tenant_max_episodes, 0, kMaxEpisodesLimit,
     "most episodes one tenant holds (0: max_episodes)"},
    {"metrics_listen", &C::metrics_listen, 0, 0,
     "HOST:PORT serving Prometheus metrics at GET /metrics (port 0 picks one); empty: off"},
};

constexpr const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};

}  // namespace

std::span<const ServeConfigKey> ServeConfigKeys() { return kKeys; }

absl::StatusOr<SimServerConfig> ServeConfig::ToServerConfig() const {
  absl::StatusOr<sim::render::EglPlatform> p = sim::render::ParseEglPlatform(platform);
  if (!p.ok()) return absl::InvalidArgumentError(absl::StrCat("config: platform: ", p.status().message()));
  SimServerConfig c;
  c.listen = listen;
  c.render_threads = render_threads;
  c.service.max_episodes = max_episodes;
  c.service.idle_timeout_s = idle_timeout_s;
  c.service.alfred_root = alfred;
  c.service.tenant_max_episodes = tenant_max_episodes;
  c.service.state_dir = state_dir;
  c.renderer.platform = *p;
  c.renderer.asset_dir = asset_dir;
  c.security = {tls_cert, tls_key, tls_client_ca, unix_socket_group};
  c.auth_tokens_file = auth_tokens_file;
  c.durability = durability;
  c.metrics_listen = metrics_listen;
  return c;
}

absl::Status ServeConfig::Validate() const {
  if (absl::Status s = rpc::CheckConfigRanges<ServeConfig>(*this, kKeys); !s.ok()) return s;
  if (std::none_of(std::begin(kLevels), std::end(kLevels), [&](const char* l) { return log_level == l; })) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config: log_level '", log_level, "' is not one of trace|debug|info|warn|error|critical|off"));
  }
  if (absl::StatusOr<rpc::LogFormat> f = rpc::ParseLogFormat("log_format", log_format); !f.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: ", f.status().message()));
  }
  absl::StatusOr<SimServerConfig> c = ToServerConfig();
  if (!c.ok()) return c.status();
  if (absl::Status s = c->Validate(); !s.ok())
    return absl::InvalidArgumentError(absl::StrCat("config: ", s.message()));
  return absl::OkStatus();
}

absl::StatusOr<ServeConfig> ParseServeConfigJson(const std::string& text, const ServeConfig& base) {
  return rpc::ParseConfigJson<ServeConfig>(text, kKeys, base);
}

std::string ServeConfigToJson(const ServeConfig& config) {
  return rpc::ConfigToJson<ServeConfig>(config, kKeys);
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
