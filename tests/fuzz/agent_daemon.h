// embertd's real server in this process, as the Agent target and the corpus
// maker run it: EmbertServer on a Unix socket under `dir`, the tiny fuzz
// model, the two-tenant tokens file (service_call.h), a state_dir with
// durability = interval, no queue delay.
#ifndef EMBERT_TESTS_FUZZ_AGENT_DAEMON_H_
#define EMBERT_TESTS_FUZZ_AGENT_DAEMON_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "embert/model/model.h"
#include "embert/server/server.h"

namespace embert::fuzz {

struct AgentDaemon {
  std::unique_ptr<model::Model> model;
  std::unique_ptr<server::EmbertServer> server;
  std::shared_ptr<grpc::Channel> channel;
  std::string state_dir;
};

// Starts it; FUZZ_CHECK fails with the reason when it cannot.
std::unique_ptr<AgentDaemon> StartAgentDaemon(const std::string& dir);

// FUZZ_CHECK that every number of `r` is finite, but the -inf of padding slots
// (`what` names it in the failure).
void CheckFinite(const v1::StepResponse& r, const char* what);

// The session the target opens before each input's calls (the seeds' steps run on it).
v1::CreateSessionRequest BaseSessionRequest();

}  // namespace embert::fuzz

#endif  // EMBERT_TESTS_FUZZ_AGENT_DAEMON_H_
