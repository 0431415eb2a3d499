// embertd: serves the EmBERT model over gRPC (DESIGN §1, §6).
#include <cstdio>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "embert/model/model.h"
#include "embert/rpc/command_line.h"
#include "embert/rpc/daemon_server.h"
#include "embert/server/config.h"
#include "embert/server/flags.h"
#include "embert/server/server.h"
#include "embert/version.h"
#include "spdlog/spdlog.h"

static int Main(int argc, char** argv) {
  // SIGTERM, SIGINT and SIGHUP are taken by sigwait() only, never by other threads
  const sigset_t signals = embert::rpc::BlockDaemonSignals();
  // before the model's buffers: closed sessions' memory goes back to the system
  embert::server::FixMmapThreshold();

  CLI::App app{"embertd: EmBERT inference server"};
  app.set_version_flag("--version", std::string("embertd ") + EMBERT_VERSION_STRING);
  embert::server::ServerFlags flags;
  embert::server::AddServerFlags(app, &flags);
  if (std::optional<int> done = embert::rpc::ParseCommandLine(app, argc, argv)) return *done;

  absl::StatusOr<embert::server::ServerConfig> config = embert::server::ResolveServerConfig(flags);
  if (!config.ok()) {
    std::fprintf(stderr, "embertd: %s\n", std::string(config.status().message()).c_str());
    return embert::rpc::kExitUsage;
  }
  config->SetUpLogging("embertd");  // operator logs on stderr, logfmt or JSON lines
  if (config->threads > 0) embert::model::SetModelThreads(config->threads);

  absl::Time t0 = absl::Now();
  embert::model::LoadOptions load;
  load.weights = *embert::model::ParseWeightMode(config->weights);  // Validate() checked it
  auto model = embert::model::Model::Load(config->model_dir, load);
  if (!model.ok()) {
    spdlog::error("event=model_load_failed dir={} error=\"{}\"", config->model_dir,
                  std::string(model.status().message()));
    return embert::rpc::kExitFailed;
  }
  spdlog::info(
      "event=model_loaded dir={} parameters={} dtype={} weights={} hidden={} layers={} gemm_kernel={} "
      "ms={:.1f}",
      config->model_dir, (*model)->parameter_count(), (*model)->weight_dtype(),
      embert::model::WeightModeName((*model)->weights()), (*model)->config().hidden_size,
      (*model)->config().num_hidden_layers, embert::model::GemmKernelName(embert::model::ActiveGemmKernel()),
      absl::ToDoubleMilliseconds(absl::Now() - t0));

  auto server = embert::server::EmbertServer::Start(*config, **model);
  if (!server.ok()) {
    spdlog::error("event=listen_failed error=\"{}\"", std::string(server.status().message()));
    return embert::rpc::kExitFailed;
  }
  for (const std::string& a : (*server)->addresses()) spdlog::info("event=listening address={}", a);
  if (!config->metrics_listen.empty()) {
    spdlog::info("event=metrics_listening address={}", (*server)->metrics_address());
  }
  spdlog::info("event=serving max_batch={} max_queue_delay_us={} threads={} max_sessions={}",
               config->max_batch, config->max_queue_delay_us, config->threads, config->max_sessions);
  if (!flags.ready_file.empty()) {
    if (absl::Status s = embert::rpc::WriteReadyFile(flags.ready_file, (*server)->addresses()); !s.ok()) {
      spdlog::error("event=ready_file_failed error=\"{}\"", std::string(s.message()));
    }
  }
  return embert::rpc::ServeUntilSignalled(signals, (*server)->daemon(), config->shutdown_grace_s);
}

int main(int argc, char** argv) { return embert::rpc::RunMain("embertd", Main, argc, argv); }
