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

template <typename T>
void Bind(CLI::App& app, ServerFlags* f, const std::string& name, T ServerConfig::*field,
          const std::string& help) {
  CLI::Option* opt = app.add_option(name, f->values.*field, help);
  f->overrides.emplace_back(opt, [field](const ServerConfig& from, ServerConfig* to) {
    to->*field = from.*field;
  });
}

}  // namespace

void AddServerFlags(CLI::App& app, ServerFlags* f) {
  const ServerConfig d;
  app.add_option("--config", f->config_file, "JSON config file (keys as the flags, with _)");
  app.add_option("--ready-file", f->ready_file,
                 "write the bound addresses to this file once serving");
  Bind(app, f, "--listen", &ServerConfig::listen,
       "address to serve on, host:port or unix:/path; repeatable (default 127.0.0.1:50051)");
  Bind(app, f, "--model-dir,--model", &ServerConfig::model_dir,
       "model folder (config.json, model.safetensors, vocab.txt); default: $EMBERT_MODEL_DIR, "
       "else the shipped models/embert-small");
  Bind(app, f, "--threads", &ServerConfig::threads, "matrix-product threads (0: all cores)");
  Bind(app, f, "--max-batch", &ServerConfig::max_batch,
       "most steps in one batch (default " + std::to_string(d.max_batch) + ")");
  Bind(app, f, "--max-queue-delay-us", &ServerConfig::max_queue_delay_us,
       "longest wait for a batch to fill, in us (default " +
           std::to_string(d.max_queue_delay_us) + ")");
  Bind(app, f, "--batch-workers", &ServerConfig::batch_workers, "threads running batches");
  Bind(app, f, "--max-sessions", &ServerConfig::max_sessions, "most open sessions");
  Bind(app, f, "--max-session-bytes", &ServerConfig::max_session_bytes,
       "most memory held by all sessions, in bytes");
  Bind(app, f, "--idle-timeout-s", &ServerConfig::idle_timeout_s,
       "idle seconds after which a session is dropped");
  Bind(app, f, "--max-message-bytes", &ServerConfig::max_message_bytes, "largest request");
  Bind(app, f, "--max-goal-chars", &ServerConfig::max_goal_chars, "longest goal, in bytes");
  Bind(app, f, "--max-instructions", &ServerConfig::max_instructions,
       "most instructions per session");
  Bind(app, f, "--max-instruction-chars", &ServerConfig::max_instruction_chars,
       "longest instruction, in bytes");
  Bind(app, f, "--shutdown-grace-s", &ServerConfig::shutdown_grace_s,
       "seconds in-flight calls get on SIGTERM/SIGINT");
  Bind(app, f, "--policy", &ServerConfig::policy,
       "the policy preset of a session that names none: embert (the paper's procedure), guided "
       "(every rule) or network (docs/api.md, Policies; default " + d.policy + ")");
  Bind(app, f, "--policy-option", &ServerConfig::policy_options,
       "KEY=VALUE on top of --policy, repeatable: a rule (loop_escape=on) or a rule's option "
       "(loop_escape.arrivals=3); docs/api.md, Policies");
  Bind(app, f, "--policies", &ServerConfig::policies,
       "the presets a session may ask for (default embert guided network)");
  Bind(app, f, "--policy-overrides", &ServerConfig::policy_overrides,
       "true|false: sessions may override rules and options (default true)");
  Bind(app, f, "--log-level", &ServerConfig::log_level,
       "trace|debug|info|warn|error|critical|off");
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
