// `embert eval`: many episodes of a split in parallel, a progress line, the
// per-task-type table of the EmBERT paper (SR, GC, PLW-SR, PLW-GC) and JSON.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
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
#include "embert/client/eval_select.h"
#include "embert/client/recording.h"
#include "nlohmann/json.hpp"

namespace embert::client {
namespace {

struct EvalFlags {
  std::string split = "valid_seen";
  DaemonFlags daemons;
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
  std::string policy;                       // "" : the server's default
  std::vector<std::string> policy_options;  // KEY=VALUE
  std::string annotations = "all";          // all | first
  std::string shard = "0/1";                // I/N: the selected tasks i with i % N == I
};

std::string FormatEta(double s) {
  const int t = static_cast<int>(std::lround(s));
  return absl::StrFormat("%d:%02d", t / 60, t % 60);
}

// what --offset, --stride, --limit and --annotations select
EvalSelection SelectionOf(const EvalFlags& f) {
  EvalSelection s;
  s.offset = f.offset;
  s.stride = f.stride;
  s.limit = f.limit;
  s.first_annotation = f.annotations == "first";
  return s;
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
  threads.reserve(static_cast<size_t>(std::min(f.jobs, n)));
  for (int j = 0; j < std::min(f.jobs, n); ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  if (progress && n > 0) std::fprintf(stderr, "\n");
  return results;
}

// the results as an EvalRun's episodes, their times summed into *time_ms; the first error's
// message in *first_error
nlohmann::json CollectEpisodes(const std::vector<EvalItem>& items,
                               const std::vector<absl::StatusOr<EpisodeRunResult>>& results,
                               std::map<std::string, double>* time_ms, std::string* first_error) {
  nlohmann::json episodes = nlohmann::json::array();
  TimeSplit time;
  for (size_t i = 0; i < items.size(); ++i) {
    const absl::StatusOr<EpisodeRunResult>& r = results[i];
    if (!r.ok()) {
      if (first_error->empty()) *first_error = std::string(r.status().message());
      episodes.push_back(EpisodeErrorJson(items[i].task_index, items[i].task, items[i].annotation,
                                          std::string(r.status().message())));
      continue;
    }
    episodes.push_back(EpisodeJson(items[i].task_index, *r));
    time += r->time;
  }
  *time_ms = TimeTotals(time);
  return episodes;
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

// what the flags say beyond the options' own checks; 2 (the error printed) when one is wrong
struct EvalPlan {
  AgentKind agent = AgentKind::kModel;
  EvalShard shard;
  std::map<std::string, std::string> policy_options;
};
int ParseEvalPlan(const EvalFlags& f, EvalPlan* plan) {
  auto agent_kind = ParseAgentKind(f.agent);
  auto shard = ParseEvalShard(f.shard);
  if (!ParsePolicyOptions(f, &plan->policy_options)) return 2;
  for (const absl::Status& s : {agent_kind.status(), shard.status()}) {
    if (s.ok()) continue;
    std::fprintf(stderr, "embert eval: %s\n", std::string(s.message()).c_str());
    return 2;
  }
  plan->agent = *agent_kind;
  plan->shard = *shard;
  return 0;
}

// the split's tasks on embert-sim, selected; 1 (the error printed) when there are none
int SelectEpisodes(const EvalFlags& f, const Connection& c, const EvalShard& shard,
                   std::vector<EvalItem>* items, int* selected_tasks) {
  v1::ListTasksResponse listed;
  absl::Status s = ListTasks(c.sim.get(), c.endpoints.retry, f.split, f.task_type, &listed);
  if (!s.ok()) {
    std::fprintf(stderr, "embert eval: ListTasks: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  *items = SelectItems(SelectionOf(f), shard, listed, selected_tasks);
  // a shard may hold no task of a small selection; the selection must hold one
  if (*selected_tasks > 0) return 0;
  std::fprintf(stderr, "embert eval: no tasks in split %s%s\n", f.split.c_str(),
               f.task_type.empty() ? "" : (" of type " + f.task_type).c_str());
  return 1;
}

// the table and the JSON of `run`; the exit code: 1 when an episode failed or the JSON cannot be written
int Report(const EvalFlags& f, const EvalRun& run, const std::string& first_error) {
  const nlohmann::json j = EvalJson(run);
  // with --json - the JSON goes to stdout and the table to stderr
  PrintEvalReport(j, f.json == "-" ? stderr : stdout);
  const int errors = j["errors"].get<int>();
  if (errors > 0)
    std::fprintf(stderr, "embert eval: %d episodes failed; first: %s\n", errors, first_error.c_str());
  if (!f.json.empty() && WriteJson(j, f.json, "eval") != 0) return 1;
  return errors == 0 ? 0 : 1;
}

int RunEval(const EvalFlags& f) {
  EvalPlan plan;
  if (int code = ParseEvalPlan(f, &plan); code != 0) return code;
  auto connection = ConnectDaemons(plan.agent, f.daemons);
  if (!connection.ok()) {
    std::fprintf(stderr, "embert eval: %s\n", std::string(connection.status().message()).c_str());
    return 1;
  }
  const Endpoints& ep = connection->endpoints;
  std::vector<EvalItem> items;
  EvalRun run;
  if (int code = SelectEpisodes(f, *connection, plan.shard, &items, &run.selected_tasks); code != 0)
    return code;
  const absl::Time t0 = absl::Now();
  const auto results = RunItems(f, ep, plan.agent, plan.policy_options, items);
  std::string first_error;
  run.episodes = CollectEpisodes(items, results, &run.time_ms, &first_error);
  run.wall_s = absl::ToDoubleSeconds(absl::Now() - t0);
  run.jobs = f.jobs;
  run.shard = plan.shard;
  const std::string policy_name = !f.policy.empty()                  ? f.policy
                                  : plan.agent == AgentKind::kExpert ? std::string("none")
                                                                     : ep.model.default_policy;
  run.settings = Settings(f, policy_name, plan.policy_options);
  return Report(f, run, first_error);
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
                  "ALFRED split folder (valid_seen), dev (every 31st of train), or generated/<split> for "
                  "procedural tasks")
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
  AddDaemonFlags(cmd, &f->daemons);
  cmd->add_option("--max-steps", f->max_steps, "step limit per episode (0: 1000)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--max-failures", f->max_failures, "failure limit (0: 10)")->check(CLI::Range(0, 1000));
  cmd->add_option("--record", f->record, "write a recording of every episode under this folder");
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
