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
#include "embert/client/eval_report.h"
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
  std::string shard = "0/1";                // I/N: the selected tasks i with i % N == I
};

// One episode of the evaluation: a task and one of its annotations.
struct EvalItem {
  std::string task;
  int annotation = 0;
  int task_index = 0;  // the task's place in the selection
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

// every stride-th task from offset, at most limit of them, then the shard's share of them;
// ALFRED's protocol runs each (trajectory, annotation) pair, --annotations first the first only
std::vector<EvalItem> SelectItems(const EvalFlags& f, const EvalShard& shard,
                                  const v1::ListTasksResponse& listed, int* selected_tasks) {
  std::vector<EvalItem> items;
  *selected_tasks = 0;
  for (int i = f.offset; i < listed.tasks_size(); i += f.stride) {
    if (f.limit > 0 && *selected_tasks >= f.limit) break;
    const int index = (*selected_tasks)++;
    if (index % shard.count != shard.index) continue;
    const v1::TaskInfo& t = listed.tasks(i);
    const int annotations = f.annotations == "first" ? 1 : std::max(1, static_cast<int>(t.num_annotations()));
    for (int a = 0; a < annotations; ++a) items.push_back({TaskRefString(t.ref()), a, index});
  }
  return items;
}

// one episode of `item` as the evaluation runs it, its recording written with --record
absl::StatusOr<EpisodeRunResult> RunItem(const EvalFlags& f, const Endpoints& ep, AgentKind agent,
                                         const std::map<std::string, std::string>& policy_options,
                                         const EvalItem& item) {
  EpisodeRunOptions o;
  o.task = item.task;
  o.annotation = item.annotation;
  o.policy = f.policy;
  o.policy_options = policy_options;
  o.agent = agent;
  o.max_steps = f.max_steps;
  o.max_failures = f.max_failures;
  o.frames = !f.record.empty();
  o.details = o.frames;
  absl::StatusOr<EpisodeRunResult> r = RunEpisode(ep, o);
  if (r.ok() && !f.record.empty()) {
    auto rec = WriteRecording(f.record, *r, f.agent, RecordFormat::kMp4);
    if (!rec.ok()) r = rec.status();
  }
  if (r.ok()) r->trajectory.clear();  // frames are on disk now
  return r;
}

// Runs the items on f.jobs threads; each result at its item's place.
std::vector<absl::StatusOr<EpisodeRunResult>> RunItems(
    const EvalFlags& f, const Endpoints& ep, AgentKind agent,
    const std::map<std::string, std::string>& policy_options, const std::vector<EvalItem>& items) {
  const int n = static_cast<int>(items.size());
  const bool progress = isatty(fileno(stderr)) != 0;  // the progress line only on a terminal
  std::vector<absl::StatusOr<EpisodeRunResult>> results(static_cast<size_t>(n),
                                                        absl::UnknownError("not run"));
  std::atomic<int> next{0};
  std::mutex mu;
  int done = 0, succeeded = 0, errors = 0;
  const absl::Time t0 = absl::Now();
  // a daemon still unreachable after an episode's retries (RetryPolicy) is gone: the episodes
  // not started yet are not run, instead of each waiting out its own retries
  std::atomic<bool> unreachable{false};
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      absl::StatusOr<EpisodeRunResult> r =
          absl::UnavailableError("not run: an earlier episode found a daemon unreachable");
      if (!unreachable) r = RunItem(f, ep, agent, policy_options, items[static_cast<size_t>(i)]);
      if (!r.ok() && (absl::IsUnavailable(r.status()) || absl::IsDeadlineExceeded(r.status())))
        unreachable = true;
      std::lock_guard<std::mutex> l(mu);
      ++done;
      succeeded += r.ok() && r->success ? 1 : 0;
      errors += r.ok() ? 0 : 1;
      results[static_cast<size_t>(i)] = std::move(r);
      if (!progress) continue;
      const double elapsed = absl::ToDoubleSeconds(absl::Now() - t0);
      std::fprintf(stderr, "\reval %s  %d/%d episodes  SR %.1f%%  errors %d  ETA %s   ", f.split.c_str(),
                   done, n, 100.0 * succeeded / std::max(1, done - errors), errors,
                   FormatEta(elapsed / done * (n - done)).c_str());
      std::fflush(stderr);
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min(f.jobs, n); ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  if (progress && n > 0) std::fprintf(stderr, "\n");
  return results;
}

// the results as one EvalRun's episodes and times; the first error's message in *first_error
EvalRun CollectRun(const std::vector<EvalItem>& items,
                   const std::vector<absl::StatusOr<EpisodeRunResult>>& results, std::string* first_error) {
  EvalRun run;
  TimeSplit time;
  for (size_t i = 0; i < items.size(); ++i) {
    const absl::StatusOr<EpisodeRunResult>& r = results[i];
    if (!r.ok()) {
      if (first_error->empty()) *first_error = std::string(r.status().message());
      run.episodes.push_back(EpisodeErrorJson(items[i].task_index, items[i].task, items[i].annotation,
                                              std::string(r.status().message())));
      continue;
    }
    run.episodes.push_back(EpisodeJson(items[i].task_index, *r));
    time.sim_call_ms += r->time.sim_call_ms;
    time.sim_world_ms += r->time.sim_world_ms;
    time.sim_render_ms += r->time.sim_render_ms;
    time.sim_queue_ms += r->time.sim_queue_ms;
    time.agent_call_ms += r->time.agent_call_ms;
    time.model_ms += r->time.model_ms;
    time.agent_server_ms += r->time.agent_server_ms;
  }
  run.time_ms = TimeTotals(time);
  return run;
}

// What the evaluation selects and how it runs episodes: shards of one evaluation share it.
nlohmann::json Settings(const EvalFlags& f, const std::string& policy_name,
                        const std::map<std::string, std::string>& policy_options) {
  return {{"split", f.split},
          {"agent", f.agent},
          {"policy", policy_name},
          {"annotations", f.annotations},
          {"selection",
           {{"task_type", f.task_type},
            {"offset", f.offset},
            {"stride", f.stride},
            {"limit", f.limit},
            {"max_steps", f.max_steps},
            {"max_failures", f.max_failures},
            {"policy_options", policy_options}}}};
}

// writes `j` to `path` ("-": stdout); 0, or 1 when it cannot
int WriteJson(const nlohmann::json& j, const std::string& path, const char* command) {
  if (path == "-") {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (out) return 0;
  std::fprintf(stderr, "embert %s: cannot write %s\n", command, path.c_str());
  return 1;
}

// --policy-option KEY=VALUE flags as a map; false (the bad one printed) for one without '='
bool ParsePolicyOptions(const EvalFlags& f, std::map<std::string, std::string>* out) {
  for (const std::string& kv : f.policy_options) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "embert eval: --policy-option '%s' is not KEY=VALUE\n", kv.c_str());
      return false;
    }
    (*out)[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return true;
}

// ListTasks of f.split; 1 (the error printed) when it fails
int ListTasks(const EvalFlags& f, const RetryPolicy& retry, v1::Simulator::Stub* sim,
              v1::ListTasksResponse* listed) {
  v1::ListTasksRequest list;
  list.set_split(f.split);
  list.set_task_type(f.task_type);
  // a read, so safe to repeat while embert-sim restarts
  grpc::Status s = CallWithRetries(retry, absl::Seconds(120), [&](grpc::ClientContext* ctx) {
    listed->Clear();
    return sim->ListTasks(ctx, list, listed);
  });
  if (s.ok()) return 0;
  std::fprintf(stderr, "embert eval: embert-sim: ListTasks: %s\n", s.error_message().c_str());
  return 1;
}

int RunEval(const EvalFlags& f) {
  // with --json - the JSON goes to stdout and the table to stderr
  FILE* report = f.json == "-" ? stderr : stdout;
  auto agent_kind = ParseAgentKind(f.agent);
  auto shard = ParseEvalShard(f.shard);
  std::map<std::string, std::string> policy_options;
  if (!ParsePolicyOptions(f, &policy_options)) return 2;
  for (const absl::Status& s : {agent_kind.status(), shard.status()}) {
    if (s.ok()) continue;
    std::fprintf(stderr, "embert eval: %s\n", std::string(s.message()).c_str());
    return 2;
  }
  auto connection = ConnectEndpoints(*agent_kind, f.sim, f.server, f.connect_timeout_s);
  if (!connection.ok()) {
    std::fprintf(stderr, "embert eval: %s\n", std::string(connection.status().message()).c_str());
    return 1;
  }
  connection->endpoints.retry.budget = absl::Seconds(f.retry_budget_s);
  const Endpoints& ep = connection->endpoints;
  v1::ListTasksResponse listed;
  if (ListTasks(f, ep.retry, connection->sim.get(), &listed) != 0) return 1;
  int selected_tasks = 0;
  const std::vector<EvalItem> items = SelectItems(f, *shard, listed, &selected_tasks);
  // a shard may hold no task of a small selection; the selection must hold one
  if (selected_tasks == 0) {
    std::fprintf(stderr, "embert eval: no tasks in split %s%s\n", f.split.c_str(),
                 f.task_type.empty() ? "" : (" of type " + f.task_type).c_str());
    return 1;
  }
  const absl::Time t0 = absl::Now();
  const auto results = RunItems(f, ep, *agent_kind, policy_options, items);
  std::string first_error;
  EvalRun run = CollectRun(items, results, &first_error);
  run.wall_s = absl::ToDoubleSeconds(absl::Now() - t0);
  run.jobs = f.jobs;
  run.shard = *shard;
  run.selected_tasks = selected_tasks;
  const std::string policy_name = !f.policy.empty()                   ? f.policy
                                  : *agent_kind == AgentKind::kExpert ? std::string("none")
                                                                      : ep.model.default_policy;
  run.settings = Settings(f, policy_name, policy_options);
  const nlohmann::json j = EvalJson(run);
  PrintEvalReport(j, report);
  const int errors = j["errors"].get<int>();
  if (errors > 0)
    std::fprintf(stderr, "embert eval: %d episodes failed; first: %s\n", errors, first_error.c_str());
  if (!f.json.empty() && WriteJson(j, f.json, "eval") != 0) return 1;
  return errors == 0 ? 0 : 1;
}

struct MergeFlags {
  std::vector<std::string> inputs;
  std::string json;
};

// `embert eval-merge`: the shards' JSONs as one evaluation's
int RunEvalMerge(const MergeFlags& f) {
  std::vector<std::pair<std::string, EvalRun>> shards;
  for (const std::string& path : f.inputs) {
    std::ifstream in(path);
    nlohmann::json j = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
    if (!in || j.is_discarded()) {
      std::fprintf(stderr, "embert eval-merge: %s: %s\n", path.c_str(), in ? "not JSON" : "cannot read it");
      return 1;
    }
    absl::StatusOr<EvalRun> run = EvalRunFromJson(j, path);
    if (!run.ok()) {
      std::fprintf(stderr, "embert eval-merge: %s\n", std::string(run.status().message()).c_str());
      return 1;
    }
    shards.emplace_back(path, *std::move(run));
  }
  absl::StatusOr<EvalRun> merged = MergeEvalRuns(shards);
  if (!merged.ok()) {
    std::fprintf(stderr, "embert eval-merge: %s\n", std::string(merged.status().message()).c_str());
    return 1;
  }
  const nlohmann::json j = EvalJson(*merged);
  PrintEvalReport(j, f.json == "-" ? stderr : stdout);
  if (!f.json.empty() && WriteJson(j, f.json, "eval-merge") != 0) return 1;
  return 0;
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
  cmd->add_option("--shard", f->shard,
                  "I/N: run only the selected tasks i with i % N == I (merge the N JSONs with eval-merge)")
      ->capture_default_str();
  cmd->callback([run, f] { *run = [f] { return RunEval(*f); }; });

  auto m = std::make_shared<MergeFlags>();
  CLI::App* merge = app.add_subcommand(
      "eval-merge", "merge the JSONs of `embert eval --shard I/N` runs into the JSON of one whole run");
  merge->add_option("inputs", m->inputs, "the N shards' JSON files")->required()->check(CLI::ExistingFile);
  merge->add_option("--json", m->json, "write the merged JSON to this file (- for stdout)");
  merge->callback([run, m] { *run = [m] { return RunEvalMerge(*m); }; });
}

}  // namespace embert::client
