#include "embert/client/command.h"

namespace embert::client {

void AddDaemonFlags(CLI::App* cmd, DaemonFlags* f) {
  cmd->add_option(
         "--server", f->server,
         "embertd address, unix:/path or host:port (default $EMBERT_SERVER, else embertd's own default)")
      ->capture_default_str();
  cmd->add_option(
         "--sim", f->sim,
         "embert-sim address, unix:/path or host:port (default $EMBERT_SIM, else embert-sim's own default)")
      ->capture_default_str();
  cmd->add_option("--retry-budget-s", f->retry_budget_s,
                  "seconds a call that fails with UNAVAILABLE or DEADLINE_EXCEEDED is retried (0: never)")
      ->check(CLI::Range(0, 3600))
      ->capture_default_str();
  cmd->add_option("--connect-timeout-s", f->connect_timeout_s, "seconds to wait for each daemon")
      ->check(CLI::Range(1, 3600));
}

absl::StatusOr<Connection> ConnectDaemons(AgentKind agent, const DaemonFlags& f) {
  absl::StatusOr<Connection> c = ConnectEndpoints(agent, f.sim, f.server, f.connect_timeout_s);
  if (c.ok()) c->endpoints.retry.budget = absl::Seconds(f.retry_budget_s);
  return c;
}

}  // namespace embert::client
