#include "embert/server/agent_service.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/panorama/panorama.h"
#include "embert/rpc/quoted_value.h"
#include "embert/server/convert.h"
#include "embert/server/step_executor.h"
#include "embert/server/validate.h"
#include "embert/version.h"
#include "google/protobuf/util/message_differencer.h"
#include "spdlog/spdlog.h"

namespace embert::server {
namespace {

// embertd_rpcs_total's children of each method, in AgentService::Method order
std::array<std::unique_ptr<rpc::MethodCalls>, 6> MethodCounters(rpc::MetricRegistry& metrics) {
  rpc::CounterFamily& rpcs = metrics.AddCounterFamily(
      "embertd_rpcs_total", "Calls of embert.v1.Agent answered, by method and final status code.",
      {"method", "code"});
  std::array<std::unique_ptr<rpc::MethodCalls>, 6> out;
  const char* names[] = {"CreateSession", "Step", "CloseSession", "GetSession", "GetModelInfo", "GetStats"};
  for (size_t i = 0; i < out.size(); ++i) out[i] = std::make_unique<rpc::MethodCalls>(rpcs, names[i]);
  return out;
}

// what CreateSession answers about `e`
void DescribeCreated(const SessionEntry& e, v1::CreateSessionResponse* response) {
  response->set_session_id(e.id);
  for (const std::string& s : e.instructions) response->add_instructions(s);
  response->set_idle_timeout_s(static_cast<uint32_t>(absl::ToInt64Seconds(e.idle_timeout)));
  absl::MutexLock l(&e.mu);
  response->set_bytes(e.session.bytes());
}

}  // namespace

AgentService::AgentService(const ServerConfig& config, const model::Model& model)
    : config_(config),
      model_(model),
      calls_("embertd"),
      calls_by_method_(MethodCounters(metrics_)),
      stats_(config.max_batch, metrics_),
      registry_({config.max_sessions, config.max_session_bytes, config.tenant_max_sessions,
                 config.tenant_max_session_bytes}),
      batcher_({config.max_batch, absl::Microseconds(config.max_queue_delay_us), config.batch_workers},
               [this](std::span<StepJob* const> jobs) { RunStepJobs(model_, jobs, &stats_); }) {
  // ServerConfig::Validate() has checked the presets and options
  for (const std::string& name : config.policies) {
    presets_[name] = std::move(policy::StepPolicy::Create(model.config(), *policy::Preset(name))).value();
  }
  default_policy_ =
      std::move(policy::StepPolicy::Create(model.config(),
                                           *policy::ResolveOptions(config.policy, config.PolicyOptionMap())))
          .value();
  metrics_.AddGaugeFunction("embertd_sessions", "Open sessions.", [this] { return registry_.size(); });
  metrics_.AddGaugeFunction("embertd_session_bytes", "Memory held by all open sessions, in bytes.",
                            [this] { return static_cast<double>(registry_.bytes()); });
  metrics_.AddGaugeFunction("embertd_queued_steps", "Steps waiting in the batcher's queue.",
                            [this] { return batcher_.queued(); });
  metrics_.AddGaugeFamily("embertd_build_info", "Always 1; the server's version as a label.", {"version"})
      .WithLabels({EMBERT_VERSION_STRING})
      .Set(1);
}

absl::StatusOr<std::shared_ptr<const policy::StepPolicy>> AgentService::SessionPolicy(
    const v1::SessionOptions& o) const {
  if (o.policy().empty() && o.policy_options().empty()) return default_policy_;
  const std::string& name = o.policy().empty() ? config_.policy : o.policy();
  if (!presets_.contains(name)) {
    return absl::InvalidArgumentError(absl::StrCat("options.policy = ", rpc::QuotedValue(name),
                                                   " is not one this server allows (",
                                                   absl::StrJoin(config_.policies, ", "), ")"));
  }
  if (o.policy_options().empty()) return o.policy().empty() ? default_policy_ : presets_.at(name);
  if (!config_.policy_overrides) {
    return absl::InvalidArgumentError(
        "options.policy_options: this server does not allow policy overrides (policy_overrides = false)");
  }
  std::map<std::string, std::string> overrides;
  if (o.policy().empty()) overrides = config_.PolicyOptionMap();  // the server's default, then the session's
  for (const auto& [k, v] : o.policy_options()) overrides[k] = v;
  absl::StatusOr<policy::PolicyOptions> options = policy::ResolveOptions(name, overrides);
  if (!options.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("options.policy_options: ", options.status().message()));
  }
  absl::StatusOr<std::unique_ptr<policy::StepPolicy>> p =
      policy::StepPolicy::Create(model_.config(), *options);
  if (!p.ok()) return p.status();
  return std::shared_ptr<const policy::StepPolicy>(std::move(*p));
}

AgentService::~AgentService() { batcher_.Stop(); }

state::v1::SessionRecord AgentService::RecordOf(const SessionEntry& e) const {
  state::v1::SessionRecord r;
  r.set_format(kSessionRecordFormat);
  r.set_session_id(e.id);
  r.set_tenant(e.tenant);
  r.set_goal(e.goal);
  for (const std::string& i : e.instructions) r.add_instructions(i);
  *r.mutable_options() = e.options;
  r.set_idle_timeout_s(static_cast<uint32_t>(absl::ToInt64Seconds(e.idle_timeout)));
  r.set_created_unix_us(absl::ToUnixMicros(e.created));
  r.set_steps(static_cast<uint32_t>(e.policy_state.steps));
  r.set_model_state(e.session.Serialize());
  r.set_policy_state(e.policy_state.Serialize());
  if (e.last_response != nullptr) *r.mutable_last_response() = *e.last_response;
  return r;
}

absl::Status AgentService::Persist(const SessionEntry& e) {
  if (store_ == nullptr) return absl::OkStatus();
  absl::Status s = store_->Append(RecordOf(e));  // a temporary: moved in
  if (!s.ok()) {
    stats_.state_write_errors++;
    spdlog::error("event=state_write_failed session={} steps={} error=\"{}\"", e.id, e.policy_state.steps,
                  std::string(s.message()));
  }
  return s;
}

absl::Status AgentService::RestoreSession(const state::v1::SessionRecord& r) {
  absl::StatusOr<model::Session> session = model_.RestoreSession(r.model_state());
  if (!session.ok()) return session.status();
  absl::StatusOr<policy::PolicyState> policy_state =
      policy::PolicyState::Parse(r.policy_state(), model_.config());
  if (!policy_state.ok()) return policy_state.status();
  absl::StatusOr<std::shared_ptr<const policy::StepPolicy>> policy = SessionPolicy(r.options());
  if (!policy.ok()) return policy.status();
  auto entry = std::make_shared<SessionEntry>();
  entry->id = r.session_id();
  entry->tenant = r.tenant();
  entry->goal = r.goal();
  entry->instructions.assign(r.instructions().begin(), r.instructions().end());
  entry->policy = *std::move(policy);
  entry->options = r.options();
  entry->idle_timeout = absl::Seconds(r.idle_timeout_s());
  entry->created = absl::FromUnixMicros(r.created_unix_us());
  {
    absl::MutexLock l(&entry->mu);
    entry->session = *std::move(session);
    entry->policy_state = *std::move(policy_state);
    if (r.has_last_response())
      entry->last_response = std::make_shared<const v1::StepResponse>(r.last_response());
  }
  return registry_.Restore(std::move(entry));
}

absl::Status AgentService::OpenStateDir() {
  if (config_.state_dir.empty()) return absl::OkStatus();
  absl::StatusOr<std::unique_ptr<SessionStore>> store = SessionStore::Open(
      config_.state_dir, config_.durability == "interval" ? Durability::kInterval : Durability::kStep);
  if (!store.ok()) return store.status();
  const absl::Time t0 = absl::Now();
  SessionStore::Loaded loaded = (*store)->Load();
  for (const std::string& line : loaded.repaired) {
    spdlog::warn("event=session_log_repaired detail=\"{}\"", line);
  }
  for (const std::string& line : loaded.dropped) {
    spdlog::warn("event=session_dropped detail=\"{}\"", line);
  }
  for (const state::v1::SessionRecord& r : loaded.records) {
    if (absl::Status s = RestoreSession(r); !s.ok()) {
      spdlog::warn("event=session_dropped session={} detail=\"cannot restore: {}\"", r.session_id(),
                   std::string(s.message()));
      (*store)->Remove(r.session_id());
      continue;
    }
    stats_.sessions_restored++;
    spdlog::info("event=session_restored session={} tenant={} steps={}", r.session_id(),
                 rpc::QuotedValue(r.tenant()), r.steps());
  }
  store_ = *std::move(store);
  spdlog::info("event=state_dir_opened dir={} durability={} restored={} dropped={} bytes={} ms={:.1f}",
               config_.state_dir, config_.durability, stats_.sessions_restored.load(),
               loaded.dropped.size() + (loaded.records.size() - stats_.sessions_restored.load()),
               store_->bytes(), absl::ToDoubleMilliseconds(absl::Now() - t0));
  return absl::OkStatus();
}

void AgentService::SyncStateDir() {
  if (store_ != nullptr) store_->Sync();
}

void AgentService::StopBatching() { batcher_.Stop(); }

void AgentService::ExpireIdleSessions() {
  for (const std::string& id : registry_.ExpireIdle()) {
    if (store_ != nullptr) store_->Remove(id);
    stats_.sessions_expired++;
    spdlog::info("event=session_expired session={}", id);
  }
}

void AgentService::RecordRefusal(const absl::Status& status, bool is_step) {
  if (status.ok()) return;
  stats_.RecordError(status.code(), is_step);
  spdlog::debug("event=refused code={} message=\"{}\"", absl::StatusCodeToString(status.code()),
                std::string(status.message()));
}

bool AgentService::AnswerRetriedCreate(const v1::CreateSessionRequest& r, const std::string& tenant,
                                       v1::CreateSessionResponse* response) {
  if (r.session_id().empty()) return false;
  absl::StatusOr<std::shared_ptr<SessionEntry>> found = registry_.Find(r.session_id(), tenant);
  if (!found.ok()) return false;
  const SessionEntry& e = **found;
  // e.instructions ends with the appended "stop."
  const bool same = e.goal == r.goal() &&
                    e.instructions.size() == static_cast<size_t>(r.instructions_size()) + 1 &&
                    std::equal(r.instructions().begin(), r.instructions().end(), e.instructions.begin()) &&
                    google::protobuf::util::MessageDifferencer::Equals(e.options, r.options());
  {
    absl::MutexLock l(&e.mu);
    if (!same || e.policy_state.steps != 0) return false;
  }
  DescribeCreated(e, response);
  spdlog::info("event=session_create_retried session={} tenant={}", e.id, rpc::QuotedValue(tenant));
  return true;
}

absl::Status AgentService::DoCreateSession(const v1::CreateSessionRequest& r, const std::string& tenant,
                                           v1::CreateSessionResponse* response) {
  if (absl::Status s = ValidateCreateSession(r, config_); !s.ok()) return s;
  if (AnswerRetriedCreate(r, tenant, response)) return absl::OkStatus();
  absl::StatusOr<std::shared_ptr<const policy::StepPolicy>> session_policy = SessionPolicy(r.options());
  if (!session_policy.ok()) return session_policy.status();
  std::vector<std::string> instructions(r.instructions().begin(), r.instructions().end());
  absl::StatusOr<model::Session> session = model_.NewSession(r.goal(), instructions);
  if (!session.ok()) return session.status();
  instructions.push_back("stop.");
  NewSessionSpec spec;
  spec.session = std::move(*session);
  spec.goal = r.goal();
  spec.instructions = std::move(instructions);
  spec.policy = *std::move(session_policy);
  spec.tenant = tenant;
  spec.options = r.options();
  spec.id = r.session_id();
  int timeout_s = r.options().idle_timeout_s() == 0 ? config_.idle_timeout_s
                                                    : static_cast<int>(r.options().idle_timeout_s());
  spec.idle_timeout = absl::Seconds(timeout_s);
  absl::StatusOr<std::shared_ptr<SessionEntry>> entry = registry_.Create(std::move(spec));
  if (!entry.ok()) {
    spdlog::warn("event=session_refused tenant={} reason=\"{}\"", rpc::QuotedValue(tenant),
                 std::string(entry.status().message()));
    return entry.status();
  }
  const SessionEntry& e = **entry;
  {
    // durable before it is acknowledged; a session that cannot be written is not created
    absl::MutexLock l(&e.mu);
    if (absl::Status s = Persist(e); !s.ok()) {
      registry_.Remove(e.id, e.tenant).IgnoreError();
      if (store_ != nullptr) store_->Remove(e.id);
      return absl::UnavailableError(absl::StrCat("the session could not be made durable: ", s.message()));
    }
  }
  DescribeCreated(e, response);
  stats_.sessions_created++;
  spdlog::info(
      "event=session_created session={} tenant={} instructions={} bytes={} idle_timeout_s={} policy={}", e.id,
      rpc::QuotedValue(tenant), e.instructions.size(), response->bytes(), timeout_s,
      e.policy->options().preset);
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* AgentService::CreateSession(grpc::CallbackServerContext* context,
                                                      const grpc::ByteBuffer* raw,
                                                      grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::CreateSessionRequest, v1::CreateSessionResponse>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoCreateSession(call->request(), call->tenant(), &call->response());
  Finish(reactor, call, s, Method::kCreateSession);
  return reactor;
}

absl::StatusOr<std::unique_ptr<StepJob>> AgentService::PrepareStep(grpc::CallbackServerContext* context,
                                                                   StepCall& call) {
  const v1::StepRequest& request = call.request();
  spdlog::debug("event=step_received session={}", rpc::QuotedValue(request.session_id()));
  if (absl::Status s = ValidateStepRequest(request, config_, model_.config()); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<SessionEntry>> entry =
      registry_.Acquire(request.session_id(), call.tenant());
  if (!entry.ok()) return entry.status();
  auto job = std::make_unique<StepJob>();
  job->session = *std::move(entry);
  // the context lives until the reactor's OnDone, after the job's answer
  job->deadline = absl::FromChrono(context->deadline());
  job->cancelled = [context] { return context->IsCancelled(); };
  bool reason_known = true;
  if (absl::Status s = OutcomeFromRequest(request, model_.config(), &job->outcome, &reason_known); !s.ok()) {
    registry_.Release(*job->session, static_cast<int64_t>(-1));
    return s;
  }
  if (!reason_known) stats_.unknown_failure_reasons++;
  panorama::PanoramaToStepInput(request.panorama(), &job->input);
  if (request.has_step()) job->expected_step = request.step();
  return job;
}

void AgentService::RecordStepAnswer(const StepCall& call, StepJob& j, absl::Time arrived,
                                    v1::StepResponse* response) {
  const v1::StepRequest& request = call.request();
  StepOutputToResponse(j.output, j.decision, request.panorama(), model_.config(), j.session->instructions,
                       request.include_tensors(), response);
  for (size_t i = 0; i < j.decision.revisions.size(); ++i) {
    const std::string_view rule = j.decision.revisions[i].rule;
    bool first = true;  // a step counts once per rule
    for (size_t k = 0; k < i; ++k) first = first && j.decision.revisions[k].rule != rule;
    if (first) stats_.RecordRevision(rule);
  }
  double queue_ms = absl::ToDoubleMilliseconds(j.started - j.enqueued);
  double server_ms = absl::ToDoubleMilliseconds(absl::Now() - arrived);
  v1::StepTiming* t = response->mutable_timing();
  t->set_queue_ms(queue_ms);
  t->set_model_ms(j.model_ms);
  t->set_server_ms(server_ms);
  t->set_batch_size(static_cast<uint32_t>(j.batch_size));
  stats_.RecordStep(server_ms, queue_ms);
  // kept for a retry of this step; the batcher runs the session's next step after this
  auto kept = std::make_shared<const v1::StepResponse>(*response);
  absl::MutexLock l(&j.session->mu);
  j.session->last_response = std::move(kept);
  // on disk before the answer (state_dir); a write error is logged and counted
  Persist(*j.session).IgnoreError();
}

void AgentService::AnswerStep(grpc::ServerUnaryReactor* reactor, StepCall* call, StepJob& j,
                              absl::Time arrived) {
  registry_.Release(*j.session, j.session_bytes);
  v1::StepResponse* response = &call->response();
  if (j.status.ok() && j.replay) {
    absl::MutexLock l(&j.session->mu);
    *response = *j.session->last_response;
    stats_.steps_replayed++;
    spdlog::info("event=step_replayed session={} step={}", j.session->id, response->step());
  } else if (j.status.ok()) {
    RecordStepAnswer(*call, j, arrived, response);
  } else {
    spdlog::warn("event=step_failed session={} code={} message=\"{}\"", j.session->id,
                 absl::StatusCodeToString(j.status.code()), std::string(j.status.message()));
  }
  Finish(reactor, call, j.status, Method::kStep);
}

grpc::ServerUnaryReactor* AgentService::Step(grpc::CallbackServerContext* context,
                                             const grpc::ByteBuffer* raw, grpc::ByteBuffer* raw_response) {
  StepCall* call;
  absl::Status admitted;
  grpc::ServerUnaryReactor* reactor =
      rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &admitted);
  absl::Time arrived = absl::Now();
  if (!admitted.ok()) {
    Finish(reactor, call, admitted, Method::kStep);
    return reactor;
  }
  absl::StatusOr<std::unique_ptr<StepJob>> job = PrepareStep(context, *call);
  if (!job.ok()) {
    Finish(reactor, call, job.status(), Method::kStep);
    return reactor;
  }
  (*job)->done = [this, reactor, call, arrived](StepJob& j) { AnswerStep(reactor, call, j, arrived); };
  SessionEntry& e = *(*job)->session;
  if (absl::Status s = batcher_.Submit(*std::move(job)); !s.ok()) {
    registry_.Release(e, static_cast<int64_t>(-1));
    Finish(reactor, call, s, Method::kStep);
  }
  return reactor;
}

absl::Status AgentService::DoCloseSession(const v1::CloseSessionRequest& request, const std::string& tenant,
                                          v1::CloseSessionResponse* response) {
  if (absl::Status s = ValidateSessionId(request.session_id()); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<SessionEntry>> entry = registry_.Remove(request.session_id(), tenant);
  if (!entry.ok()) return entry.status();
  if (store_ != nullptr) store_->Remove((*entry)->id);
  absl::MutexLock l(&(*entry)->mu);
  response->set_steps(static_cast<uint32_t>((*entry)->policy_state.steps));
  stats_.sessions_closed++;
  spdlog::info("event=session_closed session={} steps={}", (*entry)->id, response->steps());
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* AgentService::CloseSession(grpc::CallbackServerContext* context,
                                                     const grpc::ByteBuffer* raw,
                                                     grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::CloseSessionRequest, v1::CloseSessionResponse>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoCloseSession(call->request(), call->tenant(), &call->response());
  Finish(reactor, call, s, Method::kCloseSession);
  return reactor;
}

absl::Status AgentService::DoGetSession(const v1::GetSessionRequest& request, const std::string& tenant,
                                        v1::SessionInfo* response) {
  if (absl::Status s = ValidateSessionId(request.session_id()); !s.ok()) return s;
  absl::Time now = absl::Now();
  absl::Duration idle;
  absl::StatusOr<std::shared_ptr<SessionEntry>> entry = registry_.Find(request.session_id(), tenant, &idle);
  if (!entry.ok()) return entry.status();
  const SessionEntry& e = **entry;
  response->set_session_id(e.id);
  response->set_idle_s(absl::ToDoubleSeconds(idle));
  response->set_age_s(absl::ToDoubleSeconds(now - e.created));
  response->set_goal(e.goal);
  for (const std::string& i : e.instructions) response->add_instructions(i);
  response->set_idle_timeout_s(static_cast<uint32_t>(absl::ToInt64Seconds(e.idle_timeout)));
  absl::MutexLock l(&e.mu);
  response->set_steps(static_cast<uint32_t>(e.policy_state.steps));
  response->set_instruction_index(static_cast<uint32_t>(e.session.instruction_index()));
  response->set_num_instructions(static_cast<uint32_t>(e.session.num_instructions()));
  response->set_bytes(e.session.bytes() + e.policy_state.bytes());
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* AgentService::GetSession(grpc::CallbackServerContext* context,
                                                   const grpc::ByteBuffer* raw,
                                                   grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::GetSessionRequest, v1::SessionInfo>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoGetSession(call->request(), call->tenant(), &call->response());
  Finish(reactor, call, s, Method::kGetSession);
  return reactor;
}

void AgentService::DoGetModelInfo(v1::ModelInfo* r) const {
  const model::ModelConfig& c = model_.config();
  r->set_config_json(model::ModelConfigToJson(c));
  for (const std::string& a : c.actions) r->add_actions(a);
  r->set_parameter_count(model_.parameter_count());
  r->set_weight_dtype(model_.weight_dtype());
  r->set_hidden_size(static_cast<uint32_t>(c.hidden_size));
  r->set_visual_feature_dim(static_cast<uint32_t>(c.visual_feature_dim));
  for (int n : c.objects_per_view) r->add_objects_per_view(static_cast<uint32_t>(n));
  r->set_image_width(static_cast<uint32_t>(c.image_width));
  r->set_image_height(static_cast<uint32_t>(c.image_height));
  r->set_max_text_length(static_cast<uint32_t>(c.max_text_length));
  r->set_model_dir(config_.model_dir);
  r->set_server_version(EMBERT_VERSION_STRING);
  r->set_threads(static_cast<uint32_t>(config_.threads));
  r->set_gemm_kernel(model::GemmKernelName(model::ActiveGemmKernel()));
  r->set_weights(model::WeightModeName(model_.weights()));
  v1::ServerLimits* l = r->mutable_limits();
  l->set_max_sessions(static_cast<uint32_t>(config_.max_sessions));
  l->set_max_session_bytes(static_cast<uint64_t>(config_.max_session_bytes));
  l->set_idle_timeout_s(static_cast<uint32_t>(config_.idle_timeout_s));
  l->set_max_batch(static_cast<uint32_t>(config_.max_batch));
  l->set_max_queue_delay_us(static_cast<uint32_t>(config_.max_queue_delay_us));
  l->set_max_message_bytes(static_cast<uint64_t>(config_.max_message_bytes));
  l->set_max_goal_chars(static_cast<uint32_t>(config_.max_goal_chars));
  l->set_max_instructions(static_cast<uint32_t>(config_.max_instructions));
  l->set_max_instruction_chars(static_cast<uint32_t>(config_.max_instruction_chars));
  l->set_policy_overrides_allowed(config_.policy_overrides);
  r->set_default_policy(config_.policy);
  for (const std::string& p : config_.policies) r->add_policies(p);
  for (const auto& [key, value] : policy::OptionValues(default_policy_->options())) {
    (*r->mutable_policy_options())[key] = value;
  }
}

grpc::ServerUnaryReactor* AgentService::GetModelInfo(grpc::CallbackServerContext* context,
                                                     const grpc::ByteBuffer* raw,
                                                     grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::GetModelInfoRequest, v1::ModelInfo>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) DoGetModelInfo(&call->response());
  Finish(reactor, call, s, Method::kGetModelInfo);
  return reactor;
}

grpc::ServerUnaryReactor* AgentService::GetStats(grpc::CallbackServerContext* context,
                                                 const grpc::ByteBuffer* raw,
                                                 grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::GetStatsRequest, v1::ServerStats>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) {
    stats_.Snapshot(&call->response());
    call->response().set_sessions_active(static_cast<uint64_t>(registry_.size()));
    call->response().set_session_bytes(static_cast<uint64_t>(registry_.bytes()));
    if (store_ != nullptr) {
      call->response().set_state_bytes(static_cast<uint64_t>(store_->bytes()));
      call->response().set_state_syncs(static_cast<uint64_t>(store_->syncs()));
    }
    // a tenant sees its own usage only: other tenants' names are not its to know
    for (const auto& [tenant, usage] : registry_.Usage()) {
      if (tenant != call->tenant()) continue;
      v1::TenantUsage& u = (*call->response().mutable_tenants())[tenant];
      u.set_sessions_active(static_cast<uint64_t>(usage.sessions));
      u.set_session_bytes(static_cast<uint64_t>(usage.bytes));
      u.set_steps(usage.steps);
    }
  }
  Finish(reactor, call, s, Method::kGetStats);
  return reactor;
}

}  // namespace embert::server
