// The embert.v1.Agent service on gRPC's callback API: a thin adapter between
// protobuf and the model, the session registry and the step batcher. Its
// methods are raw (ByteBuffer) ones that parse their requests themselves
// (rpc::ParsedCall), so that a request that does not parse is answered
// INVALID_ARGUMENT with a message, not gRPC's bare UNIMPLEMENTED.
#ifndef EMBERT_SERVER_AGENT_SERVICE_H_
#define EMBERT_SERVER_AGENT_SERVICE_H_

#include <grpcpp/grpcpp.h>

#include <array>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "embert/model/model.h"
#include "embert/policy/policy.h"
#include "embert/rpc/metrics.h"
#include "embert/rpc/parsed_call.h"
#include "embert/rpc/server_support.h"
#include "embert/server/config.h"
#include "embert/server/session_registry.h"
#include "embert/server/session_store.h"
#include "embert/server/stats.h"
#include "embert/server/step_batcher.h"
#include "embert/v1/agent.grpc.pb.h"

namespace embert::server {

// Every method of embert.v1.Agent as a raw callback method.
using RawAgentService = v1::Agent::WithRawCallbackMethod_CreateSession<
    v1::Agent::WithRawCallbackMethod_Step<v1::Agent::WithRawCallbackMethod_CloseSession<
        v1::Agent::WithRawCallbackMethod_GetSession<v1::Agent::WithRawCallbackMethod_GetModelInfo<
            v1::Agent::WithRawCallbackMethod_GetStats<v1::Agent::Service>>>>>>;

// Thread-safe; `model` must outlive it.
class AgentService final : public RawAgentService {
 public:
  AgentService(const ServerConfig& config, const model::Model& model);
  ~AgentService() override;

  // Drops idle sessions; called periodically by the server.
  void ExpireIdleSessions();
  // Every call passes it; shutdown closes it first (rpc::CallGate).
  rpc::CallGate& calls() { return calls_; }

  // Runs every queued step and stops the batch workers; later Steps get UNAVAILABLE.
  void StopBatching();

  SessionRegistry& registry() { return registry_; }
  // Sessions closed or expired since start-up.
  uint64_t sessions_ended() const { return stats_.sessions_closed.load() + stats_.sessions_expired.load(); }

  // Opens config.state_dir and restores the sessions its logs hold (each
  // logged as event=session_restored, or event=session_dropped with the
  // reason); from then on every created session and every step is written
  // there before it is answered. UNAVAILABLE when the folder cannot be used;
  // a log that cannot be restored never fails the start-up. Call once,
  // before serving; nothing happens when state_dir is empty.
  absl::Status OpenStateDir();
  // Fsyncs what durability = interval has written since the last call.
  void SyncStateDir();

  // Every embertd_* metric (docs/operations.md, Metrics); it lives as long as the service.
  const rpc::MetricRegistry& metrics() const { return metrics_; }

  // Each parses its request (v1::CreateSessionRequest, ...) from `request`
  // and serializes its response (v1::CreateSessionResponse, ...) into
  // `response`.
  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Step(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                 grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetStats(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;

 private:
  // the methods, in the order of calls_by_method_
  enum class Method { kCreateSession, kStep, kCloseSession, kGetSession, kGetModelInfo, kGetStats };

  using StepCall = rpc::ParsedCall<v1::StepRequest, v1::StepResponse>;

  // A Step's job for the batcher: the request validated, its session
  // acquired (released again on error), its outcome and panorama converted.
  absl::StatusOr<std::unique_ptr<StepJob>> PrepareStep(grpc::CallbackServerContext* context, StepCall& call);
  // The batcher's answer to a Step: releases the session, fills the
  // response (a replay's stored one, a new step's, or the error) and
  // finishes the call.
  void AnswerStep(grpc::ServerUnaryReactor* reactor, StepCall* call, StepJob& job, absl::Time arrived);
  // A new step's response, timing and counters, kept for a retry and
  // written to the state_dir.
  void RecordStepAnswer(const StepCall& call, StepJob& job, absl::Time arrived, v1::StepResponse* response);

  // Each acts for `tenant` (rpc/auth.h) and sees only its sessions.
  absl::Status DoCloseSession(const v1::CloseSessionRequest& request, const std::string& tenant,
                              v1::CloseSessionResponse* response);
  absl::Status DoGetSession(const v1::GetSessionRequest& request, const std::string& tenant,
                            v1::SessionInfo* response);
  void DoGetModelInfo(v1::ModelInfo* response) const;
  // Counts and logs a refusal.
  void RecordRefusal(const absl::Status& status, bool is_step);
  // Finishes `reactor` with `status` and `call`'s response, counting the call
  // by method and code and a refusal.
  template <typename Call>
  void Finish(grpc::ServerUnaryReactor* reactor, Call* call, const absl::Status& status, Method method) {
    calls_by_method_[static_cast<size_t>(method)]->Record(status.code());
    RecordRefusal(status, method == Method::kStep);
    reactor->Finish(call->Reply(status));
  }
  absl::Status DoCreateSession(const v1::CreateSessionRequest& request, const std::string& tenant,
                               v1::CreateSessionResponse* response);
  // A retry of a CreateSession whose answer was lost: true, with the first
  // answer in *response, when `request` proposes the id of `tenant`'s open
  // session, asks for the same goal, instructions and options, and the
  // session has taken no step.
  bool AnswerRetriedCreate(const v1::CreateSessionRequest& request, const std::string& tenant,
                           v1::CreateSessionResponse* response);
  // The policy a CreateSession asks for; INVALID_ARGUMENT naming what the server refuses.
  absl::StatusOr<std::shared_ptr<const policy::StepPolicy>> SessionPolicy(
      const v1::SessionOptions& options) const;
  // The whole of a session as its state_dir record; e.mu held.
  state::v1::SessionRecord RecordOf(const SessionEntry& e) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu);
  // Writes the record of `e` to the state_dir (when there is one); e.mu held.
  absl::Status Persist(const SessionEntry& e) ABSL_EXCLUSIVE_LOCKS_REQUIRED(e.mu);
  // A session again from its record; the reason it cannot be when it cannot.
  absl::Status RestoreSession(const state::v1::SessionRecord& record);

  const ServerConfig config_;
  const model::Model& model_;
  rpc::CallGate calls_;
  rpc::MetricRegistry metrics_;                                       // before everything that adds to it
  std::array<std::unique_ptr<rpc::MethodCalls>, 6> calls_by_method_;  // embertd_rpcs_total, by Method
  ServerStatsRecorder stats_;
  SessionRegistry registry_;
  // the presets a session may ask for, built once; the default one with the
  // config's policy_options
  std::map<std::string, std::shared_ptr<const policy::StepPolicy>, std::less<>> presets_;
  std::shared_ptr<const policy::StepPolicy> default_policy_;
  std::unique_ptr<SessionStore> store_;  // null without a state_dir; outlives the batch workers
  StepBatcher batcher_;
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_AGENT_SERVICE_H_
