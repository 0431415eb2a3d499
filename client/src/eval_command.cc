// `embert eval`: many episodes of a split in parallel, a progress line, the
// per-task-type table of the EmBERT paper (SR, GC, PLW-SR, PLW-GC) and JSON.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/episode_runner.h"
#include "embert/client/recording.h"
#include "nlohmann/json.hpp"

namespace embert::client {
namespace {

struct EvalFlags {
  std::string split = "valid_seen";
  std::string server = DefaultServerAddress();
  std::string sim = DefaultSimAddress();
  std::string agent = "model";
  std::string task_type;
  std::string json;
  std::string record;
  int limit = 0;
  int offset = 0;
  int stride = 1;
  int jobs = 1;
  int max_steps = 0;
  int max_failures = 0;
  int connect_timeout_s = 10;
  int retry_budget_s = 60;
  std::string policy;                       // "" : the server's default
  std::vector<std::string> policy_options;  // KEY=VALUE
  std::string annotations = "all";          // all | first
};

// One episode of the evaluation: a task and one of its annotations.
struct EvalItem {
  std::string task;
  int annotation = 0;
};

struct Row {
  int episodes = 0;
  double success = 0, gc_met = 0, gc_total = 0, plw_sr_num = 0, plw_gc_num = 0, expert = 0, steps = 0;
  void Add(const EpisodeRunResult& r) {
    episodes++;
    success += r.success ? 1 : 0;
    gc_met += r.gc_met;
    gc_total += r.gc_total;
    plw_sr_num += r.plw_success * r.expert_steps;
    plw_gc_num += r.plw_gc * r.expert_steps;
    expert += r.expert_steps;
    steps += r.steps;
  }
  double sr() const { return episodes ? success / episodes : 0; }
  double gc() const { return gc_total > 0 ? gc_met / gc_total : 0; }
  double plw_sr() const { return expert > 0 ? plw_sr_num / expert : 0; }
  double plw_gc() const { return expert > 0 ? plw_gc_num / expert : 0; }
  double mean_steps() const { return episodes ? steps / episodes : 0; }
  nlohmann::json Json() const {
    return {{"episodes", episodes}, {"success_rate", sr()}, {"gc_rate", gc()},
            {"plw_sr", plw_sr()},   {"plw_gc", plw_gc()},   {"mean_steps", mean_steps()}};
  }
};

// the --task form of a listed task
std::string TaskRefString(const v1::TaskRef& ref) {
  if (!ref.has_generated()) return ref.alfred();
  return absl::StrCat("generated/", ref.generated().split(), "/", ref.generated().seed());
}

std::string FormatEta(double s) {
  const int t = static_cast<int>(s + 0.5);
  return absl::StrFormat("%d:%02d", t / 60, t % 60);
}

int RunEval(const EvalFlags& f) {
  // with --json - the JSON goes to stdout and the table to stderr; the progress line only to a terminal
  FILE* report = f.json == "-" ? stderr : stdout;
  const bool progress = isatty(fileno(stderr)) != 0;
  auto agent_kind = ParseAgentKind(f.agent);
  if (!agent_kind.ok()) {
    std::fprintf(stderr, "embert eval: %s\n", std::string(agent_kind.status().message()).c_str());
    return 2;
  }
  auto connection = ConnectEndpoints(*agent_kind, f.sim, f.server, f.connect_timeout_s);
  if (!connection.ok()) {
    std::fprintf(stderr, "embert eval: %s\n", std::string(connection.status().message()).c_str());
    return 1;
  }
  connection->endpoints.retry.budget = absl::Seconds(f.retry_budget_s);
  const Endpoints& ep = connection->endpoints;

  v1::ListTasksRequest list;
  list.set_split(f.split);
  list.set_task_type(f.task_type);
  v1::ListTasksResponse listed;
  {
    // a read, so safe to repeat while embert-sim restarts
    grpc::Status s = CallWithRetries(ep.retry, absl::Seconds(120), [&](grpc::ClientContext* ctx) {
      listed.Clear();
      return connection->sim->ListTasks(ctx, list, &listed);
    });
    if (!s.ok()) {
      std::fprintf(stderr, "embert eval: embert-sim: ListTasks: %s\n", s.error_message().c_str());
      return 1;
    }
  }
  // every stride-th task from offset, at most limit of them; ALFRED's protocol
  // runs each (trajectory, annotation) pair, --annotations first the first only
  std::vector<EvalItem> items;
  int num_tasks = 0;
  for (int i = f.offset; i < listed.tasks_size(); i += f.stride) {
    if (f.limit > 0 && num_tasks >= f.limit) break;
    ++num_tasks;
    const v1::TaskInfo& t = listed.tasks(i);
    const int annotations = f.annotations == "first" ? 1 : std::max(1, static_cast<int>(t.num_annotations()));
    for (int a = 0; a < annotations; ++a) items.push_back({TaskRefString(t.ref()), a});
  }
  std::map<std::string, std::string> policy_options;
  for (const std::string& kv : f.policy_options) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "embert eval: --policy-option '%s' is not KEY=VALUE\n", kv.c_str());
      return 2;
    }
    policy_options[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  const int n = static_cast<int>(items.size());
  if (n == 0) {
    std::fprintf(stderr, "embert eval: no tasks in split %s%s\n", f.split.c_str(),
                 f.task_type.empty() ? "" : (" of type " + f.task_type).c_str());
    return 1;
  }

  std::vector<absl::StatusOr<EpisodeRunResult>> results(static_cast<size_t>(n),
                                                        absl::UnknownError("not run"));
  std::atomic<int> next{0};
  std::mutex mu;
  int done = 0, succeeded = 0, errors = 0;
  std::string first_error;
  const absl::Time t0 = absl::Now();
  // a daemon still unreachable after an episode's retries (RetryPolicy) is gone: the episodes
  // not started yet are not run, instead of each waiting out its own retries
  std::atomic<bool> unreachable{false};
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      if (unreachable) {
        std::lock_guard<std::mutex> l(mu);
        ++done;
        ++errors;
        results[static_cast<size_t>(i)] =
            absl::UnavailableError("not run: an earlier episode found a daemon unreachable");
        continue;
      }
      EpisodeRunOptions o;
      o.task = items[static_cast<size_t>(i)].task;
      o.annotation = items[static_cast<size_t>(i)].annotation;
      o.policy = f.policy;
      o.policy_options = policy_options;
      o.agent = *agent_kind;
      o.max_steps = f.max_steps;
      o.max_failures = f.max_failures;
      o.frames = !f.record.empty();
      o.details = o.frames;
      absl::StatusOr<EpisodeRunResult> r = RunEpisode(ep, o);
      if (!r.ok() && (r.status().code() == absl::StatusCode::kUnavailable ||
                      r.status().code() == absl::StatusCode::kDeadlineExceeded)) {
        unreachable = true;
      }
      if (r.ok() && !f.record.empty()) {
        auto rec = WriteRecording(f.record, *r, f.agent, RecordFormat::kMp4);
        if (!rec.ok()) r = rec.status();
        if (r.ok()) r->trajectory.clear();  // frames are on disk now
      } else if (r.ok()) {
        r->trajectory.clear();
      }
      std::lock_guard<std::mutex> l(mu);
      ++done;
      if (r.ok()) {
        succeeded += r->success ? 1 : 0;
      } else {
        ++errors;
        if (first_error.empty()) first_error = std::string(r.status().message());
      }
      results[static_cast<size_t>(i)] = std::move(r);
      const double elapsed = absl::ToDoubleSeconds(absl::Now() - t0);
      if (!progress) continue;
      std::fprintf(stderr, "\reval %s  %d/%d episodes  SR %.1f%%  errors %d  ETA %s   ", f.split.c_str(),
                   done, n, 100.0 * succeeded / std::max(1, done - errors), errors,
                   FormatEta(elapsed / done * (n - done)).c_str());
      std::fflush(stderr);
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min(f.jobs, n); ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  if (progress) std::fprintf(stderr, "\n");
  const double wall_s = absl::ToDoubleSeconds(absl::Now() - t0);

  Row overall;
  std::map<std::string, Row> by_type;
  TimeSplit time;
  int total_steps = 0;
  std::map<std::string, int> failed;            // "MoveAhead blocked" -> failed steps
  std::map<std::string, int> revisions;         // steps each policy rule revised
  std::map<std::string, int> revision_details;  // "object_grounding:search" -> steps
  nlohmann::json detail = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    const auto& r = results[static_cast<size_t>(i)];
    if (!r.ok()) {
      detail.push_back({{"task", items[static_cast<size_t>(i)].task},
                        {"annotation", items[static_cast<size_t>(i)].annotation},
                        {"error", std::string(r.status().message())}});
      continue;
    }
    overall.Add(*r);
    by_type[r->task_type].Add(*r);
    time.sim_call_ms += r->time.sim_call_ms;
    time.sim_world_ms += r->time.sim_world_ms;
    time.sim_render_ms += r->time.sim_render_ms;
    time.sim_queue_ms += r->time.sim_queue_ms;
    time.agent_call_ms += r->time.agent_call_ms;
    time.model_ms += r->time.model_ms;
    time.agent_server_ms += r->time.agent_server_ms;
    total_steps += r->acts;
    for (const auto& [key, count] : r->failed_actions) failed[key] += count;
    for (const auto& [key, count] : r->revisions) revisions[key] += count;
    for (const auto& [key, count] : r->revision_details) revision_details[key] += count;
    detail.push_back({{"task", r->task},
                      {"annotation", r->annotation},
                      {"task_type", r->task_type},
                      {"success", r->success},
                      {"gc_met", r->gc_met},
                      {"gc_total", r->gc_total},
                      {"steps", r->steps},
                      {"expert_steps", r->expert_steps},
                      {"failures", r->failures},
                      {"end_reason", r->end_reason},
                      {"revisions", r->revisions}});
  }

  const std::string policy_name = !f.policy.empty()                   ? f.policy
                                  : *agent_kind == AgentKind::kExpert ? std::string("none")
                                                                      : ep.model.default_policy;
  std::fprintf(report,
               "\n%s, agent %s, policy %s: %d tasks, %d episodes (annotations %s; %d errors), %.1f s\n\n",
               f.split.c_str(), f.agent.c_str(), policy_name.c_str(), num_tasks, n, f.annotations.c_str(),
               errors, wall_s);
  std::fprintf(report, "%-36s %8s %7s %7s %7s %7s %10s\n", "task type", "episodes", "SR", "GC", "PLW-SR",
               "PLW-GC", "mean steps");
  auto print_row = [report](const std::string& name, const Row& r) {
    std::fprintf(report, "%-36s %8d %7.1f %7.1f %7.1f %7.1f %10.1f\n", name.c_str(), r.episodes, 100 * r.sr(),
                 100 * r.gc(), 100 * r.plw_sr(), 100 * r.plw_gc(), r.mean_steps());
  };
  for (const auto& [name, row] : by_type) print_row(name, row);
  print_row("overall", overall);

  // per-step time split; RPC = what the client saw minus what the servers did
  const double steps = std::max(1, total_steps);
  const double rpc_ms =
      std::max(0.0, time.sim_call_ms - time.sim_world_ms - time.sim_render_ms - time.sim_queue_ms) +
      std::max(0.0, time.agent_call_ms - time.agent_server_ms);
  const double model_ms = time.model_ms;
  // inside embertd but outside the model: batching wait, validation, conversion
  const double agent_other_ms = std::max(0.0, time.agent_server_ms - time.model_ms);
  std::vector<std::pair<std::string, int>> by_count(failed.begin(), failed.end());
  std::stable_sort(by_count.begin(), by_count.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  std::fprintf(report, "\nfailed actions:");
  for (size_t k = 0; k < by_count.size() && k < 8; ++k) {
    std::fprintf(report, "%s %s %d", k == 0 ? "" : ",", by_count[k].first.c_str(), by_count[k].second);
  }
  std::fprintf(report, "%s\n", by_count.empty() ? " none" : by_count.size() > 8 ? ", ..." : "");
  std::fprintf(report, "policy revisions (steps):");
  for (const auto& [key, count] : revisions) std::fprintf(report, " %s %d", key.c_str(), count);
  std::fprintf(report, "%s\n", revisions.empty() ? " none" : "");
  std::fprintf(report, "by detail:");
  for (const auto& [key, count] : revision_details) std::fprintf(report, " %s %d", key.c_str(), count);
  std::fprintf(report, "%s\n", revision_details.empty() ? " none" : "");
  std::fprintf(report, "\n%d steps, %.2f steps/s with %d jobs\n", total_steps, total_steps / wall_s, f.jobs);
  std::fprintf(report,
               "per step (ms): simulator %.2f  rendering+perception %.2f  render queue %.2f  model %.2f  "
               "embertd other %.2f  RPC+client %.2f\n",
               time.sim_world_ms / steps, time.sim_render_ms / steps, time.sim_queue_ms / steps,
               model_ms / steps, agent_other_ms / steps, rpc_ms / steps);
  if (errors > 0)
    std::fprintf(stderr, "embert eval: %d episodes failed; first: %s\n", errors, first_error.c_str());

  if (!f.json.empty()) {
    nlohmann::json types = nlohmann::json::object();
    for (const auto& [name, row] : by_type) types[name] = row.Json();
    nlohmann::json j = {{"split", f.split},
                        {"agent", f.agent},
                        {"policy", policy_name},
                        {"annotations", f.annotations},
                        {"tasks", num_tasks},
                        {"episodes", overall.episodes},
                        {"errors", errors},
                        {"success_rate", overall.sr()},
                        {"gc_rate", overall.gc()},
                        {"plw_sr", overall.plw_sr()},
                        {"plw_gc", overall.plw_gc()},
                        {"mean_steps", overall.mean_steps()},
                        {"by_task_type", types},
                        {"episodes_detail", detail},
                        {"failed_actions", failed},
                        {"revisions", revisions},
                        {"revision_details", revision_details},
                        {"steps", total_steps},
                        {"wall_s", wall_s},
                        {"steps_per_s", total_steps / wall_s},
                        {"jobs", f.jobs},
                        {"time_ms_per_step",
                         {{"simulator", time.sim_world_ms / steps},
                          {"rendering_perception", time.sim_render_ms / steps},
                          {"render_queue", time.sim_queue_ms / steps},
                          {"model", model_ms / steps},
                          {"embertd_other", agent_other_ms / steps},
                          {"rpc_client", rpc_ms / steps}}}};
    if (f.json == "-") {
      std::printf("%s\n", j.dump(2).c_str());
      return errors == 0 ? 0 : 1;
    }
    std::ofstream out(f.json);
    out << j.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "embert eval: cannot write %s\n", f.json.c_str());
      return 1;
    }
  }
  return errors == 0 ? 0 : 1;
}

}  // namespace

void AddEvalCommand(CLI::App& app, CommandRun* run) {
  auto f = std::make_shared<EvalFlags>();
  CLI::App* cmd = app.add_subcommand("eval", "evaluate an agent on a split (SR, GC, PLW-SR, PLW-GC)");
  cmd->add_option("--split", f->split,
                  "ALFRED split folder (valid_seen), or generated/<split> for procedural tasks")
      ->capture_default_str();
  cmd->add_option("--limit", f->limit, "at most this many tasks (0: all)")->check(CLI::Range(0, 10000));
  cmd->add_option("--offset", f->offset, "skip this many tasks first")->check(CLI::Range(0, 1000000));
  cmd->add_option("--stride", f->stride, "take every K-th task (a sample across task types)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--task-type", f->task_type, "only tasks of this ALFRED type");
  cmd->add_option("--jobs", f->jobs, "episodes run in parallel")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_option("--json", f->json, "write aggregate and per-episode results to this file (- for stdout)");
  cmd->add_option("--agent", f->agent, "model (embertd) or expert (the simulator's plan)")
      ->check(CLI::IsMember({"model", "expert"}))
      ->capture_default_str();
  cmd->add_option("--server", f->server,
                  "embertd address (default $EMBERT_SERVER, else embertd's own default)")
      ->capture_default_str();
  cmd->add_option("--sim", f->sim, "embert-sim address (default $EMBERT_SIM, else embert-sim's own default)")
      ->capture_default_str();
  cmd->add_option("--max-steps", f->max_steps, "step limit per episode (0: 1000)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--max-failures", f->max_failures, "failure limit (0: 10)")->check(CLI::Range(0, 1000));
  cmd->add_option("--record", f->record, "write a recording of every episode under this folder");
  cmd->add_option("--retry-budget-s", f->retry_budget_s,
                  "seconds a call that fails with UNAVAILABLE or DEADLINE_EXCEEDED is retried (0: never)")
      ->check(CLI::Range(0, 3600))
      ->capture_default_str();
  cmd->add_option("--connect-timeout-s", f->connect_timeout_s, "seconds to wait for each daemon")
      ->check(CLI::Range(1, 3600));
  cmd->add_option("--annotations", f->annotations,
                  "all: every (trajectory, annotation) pair, ALFRED's protocol; first: annotation 0 of each")
      ->check(CLI::IsMember({"all", "first"}))
      ->capture_default_str();
  cmd->add_option("--policy", f->policy,
                  "the sessions' policy preset: embert, guided, network (default: the server's, embert)");
  cmd->add_option("--policy-option", f->policy_options,
                  "KEY=VALUE rule override for every session, repeatable (docs/api.md, Policies)");
  cmd->callback([run, f] { *run = [f] { return RunEval(*f); }; });
}

}  // namespace embert::client
