#include "embert/client/episode_loop.h"

#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "embert/client/channel.h"

namespace embert::client {
namespace {

void AddTiming(const v1::ServerTiming& t, TimeSplit* split) {
  split->sim_world_ms += t.world_ms();
  split->sim_render_ms += t.render_ms();
  split->sim_queue_ms += t.queue_ms();
}

// the episode's task: an ALFRED ref, or generated/<split>/<seed>[/<task_type>]
absl::Status SetTaskRef(const std::string& task, v1::TaskRef* ref) {
  if (task.rfind("generated/", 0) != 0) {
    ref->set_alfred(task);
    return absl::OkStatus();
  }
  std::vector<std::string> parts = absl::StrSplit(task, '/');
  uint64_t seed = 0;
  if (parts.size() < 3 || parts.size() > 4 || !absl::SimpleAtoi(parts[2], &seed)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--task = \"", task, "\" is not generated/<split>/<seed>[/<task_type>]"));
  }
  ref->mutable_generated()->set_split(parts[1]);
  ref->mutable_generated()->set_seed(seed);
  if (parts.size() == 4) ref->mutable_generated()->set_task_type(parts[3]);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<v1::CreateEpisodeRequest> EpisodeRequest(const EpisodeRunOptions& o) {
  v1::CreateEpisodeRequest create;
  if (absl::Status s = SetTaskRef(o.task, create.mutable_task()); !s.ok()) return s;
  create.set_annotation(static_cast<uint32_t>(o.annotation));
  create.mutable_options()->set_max_steps(static_cast<uint32_t>(o.max_steps));
  create.mutable_options()->set_max_failures(static_cast<uint32_t>(o.max_failures));
  create.mutable_options()->set_include_labels(o.details);
  create.set_include_frames(o.frames);
  return create;
}

EpisodeLoop::EpisodeLoop(const Endpoints& endpoints, TimeSplit* time, int* retries)
    : ep_(endpoints), time_(time), retries_(retries) {}

absl::Status EpisodeLoop::Sim(const std::function<grpc::Status(grpc::ClientContext*)>& call,
                              const std::string& key) {
  return TimedCall("embert-sim", ep_.retry, ep_.rpc_timeout, call, &time_->sim_call_ms, retries_, key);
}

absl::Status EpisodeLoop::Agent(const std::function<grpc::Status(grpc::ClientContext*)>& call,
                                const std::string& key) {
  return TimedCall("embertd", ep_.retry, ep_.rpc_timeout, call, &time_->agent_call_ms, retries_, key);
}

absl::Status EpisodeLoop::OpenEpisode(v1::CreateEpisodeRequest create, v1::CreateEpisodeResponse* episode) {
  absl::Status s = Sim(
      [&](grpc::ClientContext* ctx) {
        ProposeSessionId(ctx, create.mutable_episode_id());
        return ep_.sim->CreateEpisode(ctx, create, episode);
      },
      "");
  if (!s.ok()) return s;
  episode_id_ = episode->episode_id();
  AddTiming(episode->timing(), time_);
  return absl::OkStatus();
}

absl::Status EpisodeLoop::OpenSession(const v1::CreateEpisodeResponse& episode, const std::string& policy,
                                      const std::map<std::string, std::string>& policy_options) {
  if (ep_.agent == nullptr)
    return absl::InvalidArgumentError("the model agent needs an embertd address (--server)");
  v1::CreateSessionRequest r;
  r.set_goal(episode.goal());
  for (const std::string& s : episode.instructions()) r.add_instructions(s);
  r.mutable_options()->set_policy(policy);
  for (const auto& [key, value] : policy_options)
    (*r.mutable_options()->mutable_policy_options())[key] = value;
  v1::CreateSessionResponse session;
  absl::Status s = Agent(
      [&](grpc::ClientContext* ctx) {
        ProposeSessionId(ctx, r.mutable_session_id());
        return ep_.agent->CreateSession(ctx, r, &session);
      },
      "");
  if (s.ok()) session_id_ = session.session_id();
  return s;
}

absl::Status EpisodeLoop::Step(int i, v1::StepRequest* step, v1::StepResponse* out) {
  step->set_session_id(session_id_);
  step->set_step(static_cast<uint32_t>(i));
  absl::Status s =
      Agent([&](grpc::ClientContext* ctx) { return ep_.agent->Step(ctx, *step, out); }, session_id_);
  if (!s.ok()) return s;
  const v1::StepTiming& t = out->timing();
  time_->model_ms += t.batch_size() > 1 ? t.model_ms() / t.batch_size() : t.model_ms();
  time_->agent_server_ms += t.server_ms();
  return absl::OkStatus();
}

absl::Status EpisodeLoop::ExpertAction(v1::GetExpertActionResponse* out) {
  v1::GetExpertActionRequest r;
  r.set_episode_id(episode_id_);
  return Sim([&](grpc::ClientContext* ctx) { return ep_.sim->GetExpertAction(ctx, r, out); }, episode_id_);
}

absl::Status EpisodeLoop::Act(int i, v1::ActRequest* req, v1::ActResponse* out) {
  req->set_episode_id(episode_id_);
  req->set_step(static_cast<uint32_t>(i));
  absl::Status s = Sim(
      [&](grpc::ClientContext* ctx) {
        out->Clear();
        return ep_.sim->Act(ctx, *req, out);
      },
      episode_id_);
  if (s.ok()) AddTiming(out->timing(), time_);
  return s;
}

void EpisodeLoop::Close() {
  if (!episode_id_.empty()) {
    v1::CloseEpisodeRequest r;
    r.set_episode_id(episode_id_);
    v1::CloseEpisodeResponse out;
    (void)TimedCall(
        "embert-sim", NoRetries(), absl::Seconds(5),
        [&](grpc::ClientContext* ctx) { return ep_.sim->CloseEpisode(ctx, r, &out); }, nullptr, nullptr,
        episode_id_);
    episode_id_.clear();
  }
  if (!session_id_.empty() && ep_.agent != nullptr) {
    v1::CloseSessionRequest r;
    r.set_session_id(session_id_);
    v1::CloseSessionResponse out;
    (void)TimedCall(
        "embertd", NoRetries(), absl::Seconds(5),
        [&](grpc::ClientContext* ctx) { return ep_.agent->CloseSession(ctx, r, &out); }, nullptr, nullptr,
        session_id_);
    session_id_.clear();
  }
}

}  // namespace embert::client
