// `embert run`: one episode between embert-sim and embertd, step by step.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/episode_runner.h"
#include "embert/client/recording.h"
#include "embert/rpc/task_name.h"

namespace embert::client {
namespace {

struct RunFlags {
  std::string task;
  DaemonFlags daemons;
  std::string agent = "model";
  std::string record;
  std::string record_format = "mp4";
  std::string record_views = "front";
  std::string json;
  int annotation = 0;
  std::string policy;
  int max_steps = 0;
  int max_failures = 0;
  bool quiet = false;
};

}  // namespace

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectService(const std::string& what,
                                                              const std::string& address, int timeout_s) {
  auto channel = MakeChannel(address);
  if (!channel.ok()) return channel.status();
  absl::Status s = WaitConnected(*channel, address, absl::Seconds(timeout_s));
  if (!s.ok()) {
    return absl::UnavailableError(
        absl::StrCat(what, " is not reachable: ", s.message(), " (is it running and listening there?)"));
  }
  return *channel;
}

absl::StatusOr<Connection> ConnectEndpoints(AgentKind agent, const std::string& sim_address,
                                            const std::string& agent_address, int timeout_s) {
  auto sim_channel = ConnectService("embert-sim", sim_address, timeout_s);
  if (!sim_channel.ok()) return sim_channel.status();
  Connection c;
  c.sim = v1::Simulator::NewStub(*sim_channel);
  c.endpoints.sim = c.sim.get();
  if (agent == AgentKind::kModel) {
    auto agent_channel = ConnectService("embertd", agent_address, timeout_s);
    if (!agent_channel.ok()) return agent_channel.status();
    c.agent = v1::Agent::NewStub(*agent_channel);
    c.endpoints.agent = c.agent.get();
    auto limits = FetchModelLimits(c.endpoints.agent);
    if (!limits.ok()) return limits.status();
    c.endpoints.model = *limits;
  }
  return c;
}

namespace {

// where the step lines and the result go: stderr when the JSON takes stdout (--json -)
FILE* g_report = stdout;

void PrintStep(const StepRecord& s) {
  std::string object;
  if (s.interaction) {
    object = s.detection >= 0 ? absl::StrFormat("front #%d (p=%.2f)", s.detection, s.object_prob)
                              : std::string("mask");
    if (!s.target.empty()) absl::StrAppend(&object, " -> ", s.target);
  }
  std::string revised;
  for (const std::string& rev : s.revisions) absl::StrAppend(&revised, "  (", rev, ")");
  std::fprintf(g_report, "%4d  %-15s %-48s instr %d  %s%s\n", s.step, s.action.c_str(), object.c_str(),
               s.instruction_index, s.success ? "ok" : ("FAILED " + s.failure).c_str(), revised.c_str());
  std::fflush(g_report);
}

int RunRun(const RunFlags& f) {
  g_report = f.json == "-" ? stderr : stdout;
  auto agent_kind = ParseAgentKind(f.agent);
  if (!agent_kind.ok()) {
    std::fprintf(stderr, "embert run: %s\n", std::string(agent_kind.status().message()).c_str());
    return 2;
  }
  absl::StatusOr<rpc::TaskName> task = rpc::ParseTaskName("--task", f.task);
  if (!task.ok()) {
    std::fprintf(stderr, "embert run: %s\n", std::string(task.status().message()).c_str());
    return 2;
  }
  auto connection = ConnectDaemons(*agent_kind, f.daemons);
  if (!connection.ok()) {
    std::fprintf(stderr, "embert run: %s\n", std::string(connection.status().message()).c_str());
    return 1;
  }
  const Endpoints& ep = connection->endpoints;
  EpisodeRunOptions o;
  o.task = task->ref;
  o.annotation = f.annotation;
  o.policy = f.policy;
  o.agent = *agent_kind;
  o.max_steps = f.max_steps;
  o.max_failures = f.max_failures;
  o.frames = !f.record.empty();
  o.all_views = f.record_views == "all";
  o.details = o.frames || !f.json.empty();
  if (!f.quiet) {
    std::fprintf(g_report, "task %s (annotation %d), agent %s\n", o.task.c_str(), f.annotation,
                 f.agent.c_str());
  }
  auto result = RunEpisode(ep, o, f.quiet ? nullptr : std::function<void(const StepRecord&)>(PrintStep));
  if (!result.ok()) {
    std::fprintf(stderr, "embert run: %s\n", std::string(result.status().message()).c_str());
    return 1;
  }
  const EpisodeRunResult& r = *result;
  std::fprintf(g_report, "goal: %s\n", r.goal.c_str());
  std::fprintf(g_report, "result: %s  goal conditions %d/%d  steps %d (expert %d)  failures %d  end %s\n",
               r.success ? "SUCCESS" : "failure", r.gc_met, r.gc_total, r.steps, r.expert_steps, r.failures,
               r.end_reason.c_str());
  std::fprintf(g_report, "path-weighted: SR %.3f  GC %.3f\n", r.plw_success, r.plw_gc);
  if (!f.record.empty()) {
    RecordOptions options;
    options.format = f.record_format == "png" ? RecordFormat::kPng : RecordFormat::kMp4;
    options.views = o.all_views ? RecordViews::kAll : RecordViews::kFront;
    auto rec = WriteRecording(f.record, r, f.agent, options);
    if (!rec.ok()) {
      std::fprintf(stderr, "embert run: recording: %s\n", std::string(rec.status().message()).c_str());
      return 1;
    }
    std::fprintf(g_report, "recording: %s (%d frames, %s)\n", rec->dir.c_str(), rec->frames,
                 rec->video.empty() ? "PNG frames" : "episode.mp4");
  }
  if (f.json == "-") {
    std::printf("%s\n", TrajectoryJson(r, f.agent).c_str());
  } else if (!f.json.empty()) {
    std::ofstream out(f.json);
    out << TrajectoryJson(r, f.agent) << "\n";
    if (!out) {
      std::fprintf(stderr, "embert run: cannot write %s\n", f.json.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

void AddRunCommand(CLI::App& app, CommandRun* run) {
  auto f = std::make_shared<RunFlags>();
  CLI::App* cmd = app.add_subcommand("run", "run one episode: embert-sim observations, embertd actions");
  cmd->add_option("--task", f->task,
                  "ALFRED task <split>/<task>/<trial> (or the path of its folder or traj_data.json), or "
                  "generated/<split>/<seed>[/<task_type>]")
      ->required();
  cmd->add_option("--annotation", f->annotation, "language annotation index")->check(CLI::Range(0, 100));
  AddDaemonFlags(cmd, &f->daemons);
  cmd->add_option("--agent", f->agent, "model (embertd) or expert (the simulator's plan)")
      ->check(CLI::IsMember({"model", "expert"}))
      ->capture_default_str();
  cmd->add_option("--max-steps", f->max_steps, "step limit (0: 1000)")->check(CLI::Range(0, 1000));
  cmd->add_option("--max-failures", f->max_failures, "failure limit (0: 10)")->check(CLI::Range(0, 1000));
  cmd->add_option("--record", f->record, "write a recording of the episode under this folder");
  cmd->add_option("--record-format", f->record_format, "mp4 (H.264) or png")
      ->check(CLI::IsMember({"mp4", "png"}))
      ->capture_default_str();
  cmd->add_option("--record-views", f->record_views,
                  "front (the front view beside the map) or all (front, right, back, left and the map)")
      ->check(CLI::IsMember({"front", "all"}))
      ->capture_default_str();
  cmd->add_option("--json", f->json, "write the trajectory and result as JSON to this file (- for stdout)");
  cmd->add_flag("--quiet", f->quiet, "print only the result");
  cmd->add_option("--policy", f->policy,
                  "the session's policy preset: embert, guided, network (default: the server's, embert)");
  cmd->callback([run, f] { *run = [f] { return RunRun(*f); }; });
}

}  // namespace embert::client
