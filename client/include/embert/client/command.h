// How the embert binary's subcommands plug in: each Add*Command registers its
// subcommand (with its own options) on the app; when parsing selects it, its
// callback stores the function that main() then runs, whose value is the exit code.
#ifndef EMBERT_CLIENT_COMMAND_H_
#define EMBERT_CLIENT_COMMAND_H_

#include <functional>

#include <string>

#include <google/protobuf/message.h>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "embert/client/channel.h"
#include "embert/client/episode_runner.h"

namespace embert::client {

using CommandRun = std::function<int()>;

// The flags of every subcommand that drives both daemons (run, eval, dagger).
struct DaemonFlags {
  std::string server = DefaultServerAddress();
  std::string sim = DefaultSimAddress();
  int connect_timeout_s = 10;
  int retry_budget_s = 60;
};

// Adds --server, --sim, --retry-budget-s and --connect-timeout-s (daemon_flags.cc).
void AddDaemonFlags(CLI::App* cmd, DaemonFlags* f);

// ConnectEndpoints with the flags' addresses and timeout, its retry budget theirs.
absl::StatusOr<Connection> ConnectDaemons(AgentKind agent, const DaemonFlags& f);

// A message as the subcommands print it: protobuf's JSON mapping with the
// proto's field names, every field present, indented (admin_command.cc).
std::string ProtoJson(const google::protobuf::Message& message);

// `embert bench server ...`: load generator for embertd (bench_server.cc).
void AddBenchCommand(CLI::App& app, CommandRun* run);
// `embert run`, `embert eval`, `embert session ...` (run_command.cc, eval_command.cc, session_command.cc).
void AddRunCommand(CLI::App& app, CommandRun* run);
void AddEvalCommand(CLI::App& app, CommandRun* run);
void AddSessionCommand(CLI::App& app, CommandRun* run);
// `embert dagger`: DAgger rollouts into training shards (dagger_command.cc).
void AddDaggerCommand(CLI::App& app, CommandRun* run);
// `embert health`, `embert info`, `embert stats` (admin_command.cc).
void AddAdminCommands(CLI::App& app, CommandRun* run);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_COMMAND_H_
