// The embert.v1.Agent service on gRPC's callback API: a thin adapter between
// protobuf and the model, the session registry and the step batcher.
#ifndef EMBERT_SERVER_AGENT_SERVICE_H_
#define EMBERT_SERVER_AGENT_SERVICE_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include <map>
#include <memory>
#include "absl/status/status.h"
#include "embert/model/model.h"
#include "embert/rpc/server_support.h"

#include "embert/policy/policy.h"
#include "embert/server/config.h"
#include "embert/server/session_registry.h"
#include "embert/server/stats.h"
#include "embert/server/step_batcher.h"
#include "embert/v1/agent.grpc.pb.h"

namespace embert::server {

// Thread-safe; `model` must outlive it.
class AgentService final : public v1::Agent::CallbackService {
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

  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context,
                                          const v1::CreateSessionRequest* request,
                                          v1::CreateSessionResponse* response) override;
  grpc::ServerUnaryReactor* Step(grpc::CallbackServerContext* context,
                                 const v1::StepRequest* request,
                                 v1::StepResponse* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* context,
                                       const v1::GetSessionRequest* request,
                                       v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const v1::GetModelInfoRequest* request,
                                         v1::ModelInfo* response) override;
  grpc::ServerUnaryReactor* GetStats(grpc::CallbackServerContext* context,
                                     const v1::GetStatsRequest* request,
                                     v1::ServerStats* response) override;

 private:
  absl::Status DoCreateSession(const v1::CreateSessionRequest& request,
                               v1::CreateSessionResponse* response);
  // The policy a CreateSession asks for; INVALID_ARGUMENT naming what the server refuses.
  absl::StatusOr<std::shared_ptr<const policy::StepPolicy>> SessionPolicy(
      const v1::SessionOptions& options) const;
  // Finishes `reactor` with `status`, counting a refusal.
  void Finish(grpc::ServerUnaryReactor* reactor, const absl::Status& status, bool is_step);

  const ServerConfig config_;
  const model::Model& model_;
  rpc::CallGate calls_;
  ServerStatsRecorder stats_;
  SessionRegistry registry_;
  // the presets a session may ask for, built once; the default one with the
  // config's policy_options
  std::map<std::string, std::shared_ptr<const policy::StepPolicy>, std::less<>> presets_;
  std::shared_ptr<const policy::StepPolicy> default_policy_;
  StepBatcher batcher_;
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_AGENT_SERVICE_H_
