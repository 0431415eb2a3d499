// Fuzz target for embertd's state_dir (server/session_store.h): the input is
// one session's log file, put in a fresh state_dir as the session's
// <id>.log (the id of its last good record when that is a session id), once
// as it is and once with every frame's checksum made right. The start-up path
// reads it: AgentService::OpenStateDir restores the session (model state,
// policy state, options) or drops it, and must succeed either way; a session
// restored then takes a real step (RunStepJobs: policy and model) whose
// outputs, when it succeeds, are finite, as is the last response it keeps for
// a retry.
#include <cmath>
#include <filesystem>

#include "agent_daemon.h"
#include "embert/server/agent_service.h"
#include "embert/server/session_store.h"
#include "embert/server/step_executor.h"
#include "embert/server/validate.h"
#include "fuzz_target.h"

namespace {

namespace server = embert::server;

struct Fixture {
  std::unique_ptr<embert::model::Model> model;
  server::ServerConfig config;
  std::vector<float> features;
  std::vector<embert::model::DetectionInput> detections;
  embert::rpc::MetricRegistry metrics;
  std::unique_ptr<server::ServerStatsRecorder> stats;
};
Fixture* fixture = nullptr;

bool IsSessionId(const std::string& id) { return server::ValidateSessionId(id).ok(); }

void StepRestored(server::AgentService& service, const embert::state::v1::SessionRecord& record) {
  auto entry = service.registry().Acquire(record.session_id(), record.tenant());
  FUZZ_CHECK(entry.ok(), "the restored session cannot be acquired: %s", entry.status().ToString().c_str());
  {
    // a retry of the last step would answer with it
    absl::MutexLock l(&(*entry)->mu);
    if ((*entry)->last_response != nullptr)
      embert::fuzz::CheckFinite(*(*entry)->last_response, "a restored session's last response");
  }
  server::StepJob job;
  job.session = *entry;
  for (int v = 0; v < embert::model::kNumViews; ++v) {
    const int n = std::min<int>(1, fixture->model->config().objects_per_view[static_cast<size_t>(v)]);
    job.input.input.views[static_cast<size_t>(v)].detections = {fixture->detections.data(),
                                                                static_cast<size_t>(n)};
  }
  server::StepJob* jobs[] = {&job};
  server::RunStepJobs(*fixture->model, jobs, fixture->stats.get());
  service.registry().Release(*job.session, job.session_bytes);
  if (!job.status.ok()) return;
  for (float p : job.output.action_probs)
    FUZZ_CHECK(std::isfinite(p), "a restored session's step gave %g", p);
}

void Restore(const std::string& log) {
  const std::string sessions = fixture->config.state_dir + "/sessions";
  std::error_code ec;
  std::filesystem::remove_all(sessions, ec);
  std::filesystem::create_directories(sessions, ec);
  const server::ParsedLog parsed = server::ParseLog(log);
  const std::string id = parsed.last.has_value() && IsSessionId(parsed.last->session_id())
                             ? parsed.last->session_id()
                             : std::string(32, '0');
  FUZZ_CHECK(embert::fuzz::WriteFileBytes(sessions + "/" + id + ".log", log), "cannot write the log");
  server::AgentService service(fixture->config, *fixture->model);
  absl::Status opened = service.OpenStateDir();
  FUZZ_CHECK(opened.ok(), "the state_dir does not open: %s", opened.ToString().c_str());
  FUZZ_CHECK(service.registry().size() <= 1, "one log restored %d sessions", service.registry().size());
  FUZZ_CHECK(!embert::fuzz::ExpectAccepted() || service.registry().size() == 1,
             "a seed log restored nothing");
  if (service.registry().size() == 1) StepRestored(service, *parsed.last);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  embert::fuzz::QuietLogs();
  fixture = new Fixture;
  fixture->config.model_dir = embert::fuzz::FuzzModelDir();
  fixture->config.state_dir = embert::fuzz::ScratchDir("session_log");
  fixture->config.durability = "interval";
  auto model = embert::model::Model::Load(fixture->config.model_dir);
  FUZZ_CHECK(model.ok(), "%s", model.status().ToString().c_str());
  fixture->model = *std::move(model);
  fixture->features.assign(static_cast<size_t>(fixture->model->config().visual_feature_dim), 0.25f);
  fixture->detections.push_back({10, 20, 60, 80, 0.9f, fixture->features.data()});
  fixture->stats = std::make_unique<server::ServerStatsRecorder>(1, fixture->metrics);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const std::string& log : embert::fuzz::AsWrittenAndChecksummed(data, size)) Restore(log);
  return 0;
}
