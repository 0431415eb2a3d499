#include "agent_daemon.h"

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

v1::CreateSessionRequest BaseSessionRequest() {
  v1::CreateSessionRequest r;
  r.set_goal("put a washed apple in the fridge.");
  r.add_instructions("walk to the sink.");
  r.add_instructions("wash the apple.");
  return r;
}

}  // namespace embert::fuzz
