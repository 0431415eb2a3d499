#include "sim_daemon.h"

#include "embert/sim/alfred.h"
#include "fuzz_target.h"
#include "service_call.h"

namespace embert::fuzz {

std::unique_ptr<SimDaemon> StartSimDaemon(const std::string& dir) {
  auto d = std::make_unique<SimDaemon>();
  sim_worker::SimServerConfig c;
  c.listen = {"unix:" + dir + "/sim.sock"};
  c.service.alfred_root = sim::DefaultAlfredRoot();
  c.service.max_episodes = 16;
  c.service.idle_timeout_s = 86400;
  c.service.state_dir = d->state_dir = dir + "/state";
  c.durability = "interval";
  c.auth_tokens_file = WriteTokensFile(dir);
  auto server = sim_worker::SimServer::Start(c);
  FUZZ_CHECK(server.ok(), "%s", server.status().ToString().c_str());
  d->server = *std::move(server);
  d->channel = UnixChannel(dir + "/sim.sock");
  return d;
}

}  // namespace embert::fuzz
