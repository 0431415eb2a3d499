#include "agent_daemon.h"

#include <cmath>

#include "fuzz_target.h"
#include "service_call.h"

namespace embert::fuzz {

std::unique_ptr<AgentDaemon> StartAgentDaemon(const std::string& dir) {
  auto d = std::make_unique<AgentDaemon>();
  server::ServerConfig c;
  c.model_dir = FuzzModelDir();
  c.listen = {"unix:" + dir + "/agent.sock"};
  c.threads = 1;
  c.max_queue_delay_us = 0;
  c.max_sessions = 64;
  c.auth_tokens_file = WriteTokensFile(dir);
  c.state_dir = d->state_dir = dir + "/state";
  c.durability = "interval";
  c.durability_interval_ms = 1000;
  auto model = model::Model::Load(c.model_dir);
  FUZZ_CHECK(model.ok(), "%s", model.status().ToString().c_str());
  d->model = *std::move(model);
  auto server = server::EmbertServer::Start(c, *d->model);
  FUZZ_CHECK(server.ok(), "%s", server.status().ToString().c_str());
  d->server = *std::move(server);
  d->channel = UnixChannel(dir + "/agent.sock");
  return d;
}

void CheckFinite(const v1::StepResponse& r, const char* what) {
  bool finite = std::isfinite(r.next_instruction_prob()) && std::isfinite(r.next_instruction_logit());
  for (float v : r.action_probs()) finite = finite && std::isfinite(v);
  for (float v : r.action_logits()) finite = finite && std::isfinite(v);
  // padding slots of the object tensors are -inf (agent.proto)
  for (float v : r.object_logits()) finite = finite && (std::isfinite(v) || v == -INFINITY);
  for (float v : r.receptacle_logits()) finite = finite && (std::isfinite(v) || v == -INFINITY);
  for (float v : r.state()) finite = finite && std::isfinite(v);
  for (const v1::ObjectChoice* c : {&r.object(), &r.navigation_target(), &r.receptacle()}) {
    finite = finite && std::isfinite(c->prob());
  }
  FUZZ_CHECK(finite, "%s carries a non-finite number", what);
}

v1::CreateSessionRequest BaseSessionRequest() {
  v1::CreateSessionRequest r;
  r.set_goal("put a washed apple in the fridge.");
  r.add_instructions("walk to the sink.");
  r.add_instructions("wash the apple.");
  return r;
}

}  // namespace embert::fuzz
