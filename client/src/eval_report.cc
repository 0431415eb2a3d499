#include "embert/client/eval_report.h"

#include <algorithm>
#include <set>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace embert::client {
namespace {

// the time_ms_per_step keys, in the order the summary line prints them
constexpr const char* kTimeKeys[] = {"simulator", "rendering_perception", "render_queue",
                                     "model",     "embertd_other",        "rpc_client"};

// one row of the table: sums over episodes_detail entries
struct Row {
  int episodes = 0;
  double success = 0, gc_met = 0, gc_total = 0, plw_sr_num = 0, plw_gc_num = 0, expert = 0, steps = 0;
  void Add(const nlohmann::json& d) {
    const double expert_steps = d["expert_steps"].get<double>();
    episodes++;
    success += d["success"].get<bool>() ? 1 : 0;
    gc_met += d["gc_met"].get<double>();
    gc_total += d["gc_total"].get<double>();
    plw_sr_num += d["plw_success"].get<double>() * expert_steps;
    plw_gc_num += d["plw_gc"].get<double>() * expert_steps;
    expert += expert_steps;
    steps += d["steps"].get<double>();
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

void AddCounts(const nlohmann::json& counts, std::map<std::string, int>* into) {
  for (const auto& [key, count] : counts.items()) (*into)[key] += count.get<int>();
}

// what the episodes add up to
struct Totals {
  Row overall;
  std::map<std::string, Row> by_type;
  std::map<std::string, int> failed, revisions, revision_details;
  std::set<int> tasks;
  int acts = 0, errors = 0;
};

Totals SumEpisodes(const nlohmann::json& episodes) {
  Totals t;
  for (const nlohmann::json& d : episodes) {
    t.tasks.insert(d["task_index"].get<int>());
    if (d.contains("error")) {
      ++t.errors;
      continue;
    }
    t.overall.Add(d);
    t.by_type[d["task_type"].get<std::string>()].Add(d);
    t.acts += d["acts"].get<int>();
    AddCounts(d["failed_actions"], &t.failed);
    AddCounts(d["revisions"], &t.revisions);
    AddCounts(d["revision_details"], &t.revision_details);
  }
  return t;
}

void PrintCounts(FILE* out, const char* title, const nlohmann::json& counts) {
  std::fprintf(out, "%s", title);
  for (const auto& [key, count] : counts.items()) std::fprintf(out, " %s %d", key.c_str(), count.get<int>());
  std::fprintf(out, "%s\n", counts.empty() ? " none" : "");
}

void PrintTable(const nlohmann::json& j, FILE* out) {
  std::fprintf(out, "%-36s %8s %7s %7s %7s %7s %10s\n", "task type", "episodes", "SR", "GC", "PLW-SR",
               "PLW-GC", "mean steps");
  auto print_row = [out](const std::string& name, const nlohmann::json& r) {
    std::fprintf(out, "%-36s %8d %7.1f %7.1f %7.1f %7.1f %10.1f\n", name.c_str(), r["episodes"].get<int>(),
                 100 * r["success_rate"].get<double>(), 100 * r["gc_rate"].get<double>(),
                 100 * r["plw_sr"].get<double>(), 100 * r["plw_gc"].get<double>(),
                 r["mean_steps"].get<double>());
  };
  for (const auto& [name, row] : j["by_task_type"].items()) print_row(name, row);
  print_row("overall", j);
}

// INVALID_ARGUMENT "PATH: KEY is missing or not TYPE" unless `ok` holds for j[key]
absl::Status Expect(const nlohmann::json& j, const std::string& path, const char* key, const char* type,
                    bool (nlohmann::json::*ok)() const noexcept) {
  if (j.is_object() && j.contains(key) && (j[key].*ok)()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", key, " is missing or not ", type));
}

absl::Status CheckEvalJson(const nlohmann::json& j, const std::string& path) {
  using J = nlohmann::json;
  for (const char* key : {"split", "agent", "policy", "annotations"}) {
    if (auto s = Expect(j, path, key, "a string", &J::is_string); !s.ok()) return s;
  }
  for (const char* key : {"selection", "shard", "time_ms_per_step"}) {
    if (auto s = Expect(j, path, key, "an object", &J::is_object); !s.ok()) return s;
  }
  for (const char* key : {"selected_tasks", "steps", "jobs"}) {
    if (auto s = Expect(j, path, key, "an integer", &J::is_number_integer); !s.ok()) return s;
  }
  if (auto s = Expect(j, path, "wall_s", "a number", &J::is_number); !s.ok()) return s;
  if (auto s = Expect(j, path, "episodes_detail", "an array", &J::is_array); !s.ok()) return s;
  for (const char* key : {"index", "count"}) {
    if (auto s = Expect(j["shard"], path + ": shard", key, "an integer", &J::is_number_integer); !s.ok())
      return s;
  }
  for (const char* key : kTimeKeys) {
    if (auto s = Expect(j["time_ms_per_step"], path + ": time_ms_per_step", key, "a number", &J::is_number);
        !s.ok()) {
      return s;
    }
  }
  for (const nlohmann::json& d : j["episodes_detail"]) {
    if (auto s = Expect(d, path + ": episodes_detail[]", "task_index", "an integer", &J::is_number_integer);
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

// "PATH: KEY = A but FIRST has B" for the first setting in which the two differ
absl::Status SettingsDiffer(const nlohmann::json& a, const std::string& path, const nlohmann::json& b,
                            const std::string& first) {
  for (const auto& [key, value] : b.items()) {
    const nlohmann::json mine = a.contains(key) ? a[key] : nlohmann::json();
    if (mine != value) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": ", key, " = ", mine.dump(), " but ", first,
                                                     " has ", value.dump(),
                                                     "; shards of one evaluation share their settings"));
    }
  }
  return absl::InvalidArgumentError(absl::StrCat(path, " has settings ", first, " lacks"));
}

// each task of `run`'s shard, and only those
absl::Status CheckShardTasks(const EvalRun& run, const std::string& path) {
  std::set<int> tasks;
  const std::string which = absl::StrCat(path, " (shard ", run.shard.index, "/", run.shard.count, ")");
  for (const nlohmann::json& d : run.episodes) {
    const int t = d["task_index"].get<int>();
    if (t < 0 || t >= run.selected_tasks || t % run.shard.count != run.shard.index) {
      return absl::InvalidArgumentError(
          absl::StrCat(which, " holds task_index ", t, ", which is not its shard's"));
    }
    tasks.insert(t);
  }
  for (int t = run.shard.index; t < run.selected_tasks; t += run.shard.count) {
    if (!tasks.contains(t)) {
      return absl::InvalidArgumentError(
          absl::StrCat(which, " lacks task_index ", t, " of the ", run.selected_tasks, " selected"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<EvalShard> ParseEvalShard(const std::string& text) {
  std::vector<std::string> parts = absl::StrSplit(text, '/');
  EvalShard s;
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &s.index) || !absl::SimpleAtoi(parts[1], &s.count) ||
      s.index < 0 || s.count < 1 || s.index >= s.count || s.count > kMaxEvalShards) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--shard = \"", text, "\" is not I/N with 0 <= I < N <= ", kMaxEvalShards, " (e.g. 0/4)"));
  }
  return s;
}

nlohmann::json EpisodeOutcomeJson(const EpisodeRunResult& r) {
  return {{"task", r.task},           {"annotation", r.annotation},
          {"task_type", r.task_type}, {"success", r.success},
          {"gc_met", r.gc_met},       {"gc_total", r.gc_total},
          {"steps", r.steps},         {"expert_steps", r.expert_steps},
          {"failures", r.failures},   {"end_reason", r.end_reason}};
}

nlohmann::json EpisodeJson(int task_index, const EpisodeRunResult& r) {
  nlohmann::json j = EpisodeOutcomeJson(r);
  j.update({{"task_index", task_index},
            {"plw_success", r.plw_success},
            {"plw_gc", r.plw_gc},
            {"acts", r.acts},
            {"revisions", r.revisions},
            {"revision_details", r.revision_details},
            {"failed_actions", r.failed_actions}});
  return j;
}

nlohmann::json EpisodeErrorJson(int task_index, const std::string& task, int annotation,
                                const std::string& error) {
  return {{"task_index", task_index}, {"task", task}, {"annotation", annotation}, {"error", error}};
}

std::map<std::string, double> TimeTotals(const TimeSplit& t) {
  // RPC = what the client saw minus what the servers did; embertd other = batching wait,
  // validation and conversion, inside embertd but outside the model
  const double rpc = std::max(0.0, t.sim_call_ms - t.sim_world_ms - t.sim_render_ms - t.sim_queue_ms) +
                     std::max(0.0, t.agent_call_ms - t.agent_server_ms);
  return {{"simulator", t.sim_world_ms},
          {"rendering_perception", t.sim_render_ms},
          {"render_queue", t.sim_queue_ms},
          {"model", t.model_ms},
          {"embertd_other", std::max(0.0, t.agent_server_ms - t.model_ms)},
          {"rpc_client", rpc}};
}

nlohmann::json EvalJson(const EvalRun& run) {
  const Totals t = SumEpisodes(run.episodes);
  nlohmann::json types = nlohmann::json::object();
  for (const auto& [name, row] : t.by_type) types[name] = row.Json();
  nlohmann::json per_step = nlohmann::json::object();
  for (const char* key : kTimeKeys) {
    per_step[key] = (run.time_ms.contains(key) ? run.time_ms.at(key) : 0.0) / std::max(1, t.acts);
  }
  nlohmann::json j = run.settings;
  j.update({{"shard", {{"index", run.shard.index}, {"count", run.shard.count}}},
            {"selected_tasks", run.selected_tasks},
            {"tasks", t.tasks.size()},
            {"episodes", t.overall.episodes},
            {"errors", t.errors},
            {"success_rate", t.overall.sr()},
            {"gc_rate", t.overall.gc()},
            {"plw_sr", t.overall.plw_sr()},
            {"plw_gc", t.overall.plw_gc()},
            {"mean_steps", t.overall.mean_steps()},
            {"by_task_type", types},
            {"episodes_detail", run.episodes},
            {"failed_actions", t.failed},
            {"revisions", t.revisions},
            {"revision_details", t.revision_details},
            {"steps", t.acts},
            {"wall_s", run.wall_s},
            {"steps_per_s", run.wall_s > 0 ? t.acts / run.wall_s : 0.0},
            {"jobs", run.jobs},
            {"time_ms_per_step", per_step}});
  return j;
}

void PrintEvalReport(const nlohmann::json& j, FILE* out) {
  const int episodes = j["episodes"].get<int>(), errors = j["errors"].get<int>();
  const nlohmann::json& shard = j["shard"];
  const std::string shard_note =
      shard["count"].get<int>() > 1
          ? absl::StrCat(", shard ", shard["index"].get<int>(), "/", shard["count"].get<int>())
          : "";
  std::fprintf(
      out, "\n%s, agent %s, policy %s%s: %d tasks, %d episodes (annotations %s; %d errors), %.1f s\n\n",
      j["split"].get<std::string>().c_str(), j["agent"].get<std::string>().c_str(),
      j["policy"].get<std::string>().c_str(), shard_note.c_str(), j["tasks"].get<int>(), episodes + errors,
      j["annotations"].get<std::string>().c_str(), errors, j["wall_s"].get<double>());
  PrintTable(j, out);
  std::vector<std::pair<std::string, int>> by_count;
  for (const auto& [key, count] : j["failed_actions"].items()) by_count.emplace_back(key, count.get<int>());
  std::stable_sort(by_count.begin(), by_count.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  std::fprintf(out, "\nfailed actions:");
  for (size_t k = 0; k < by_count.size() && k < 8; ++k) {
    std::fprintf(out, "%s %s %d", k == 0 ? "" : ",", by_count[k].first.c_str(), by_count[k].second);
  }
  std::fprintf(out, "%s\n", by_count.empty() ? " none" : by_count.size() > 8 ? ", ..." : "");
  PrintCounts(out, "policy revisions (steps):", j["revisions"]);
  PrintCounts(out, "by detail:", j["revision_details"]);
  const nlohmann::json& ms = j["time_ms_per_step"];
  std::fprintf(out, "\n%d steps, %.2f steps/s with %d jobs\n", j["steps"].get<int>(),
               j["steps_per_s"].get<double>(), j["jobs"].get<int>());
  std::fprintf(out,
               "per step (ms): simulator %.2f  rendering+perception %.2f  render queue %.2f  model %.2f  "
               "embertd other %.2f  RPC+client %.2f\n",
               ms["simulator"].get<double>(), ms["rendering_perception"].get<double>(),
               ms["render_queue"].get<double>(), ms["model"].get<double>(), ms["embertd_other"].get<double>(),
               ms["rpc_client"].get<double>());
}

absl::StatusOr<EvalRun> EvalRunFromJson(const nlohmann::json& j, const std::string& path) {
  if (absl::Status s = CheckEvalJson(j, path); !s.ok()) return s;
  EvalRun run;
  for (const char* key : {"split", "agent", "policy", "annotations", "selection"}) run.settings[key] = j[key];
  run.shard = {j["shard"]["index"].get<int>(), j["shard"]["count"].get<int>()};
  run.selected_tasks = j["selected_tasks"].get<int>();
  run.episodes = j["episodes_detail"];
  const int steps = std::max(1, j["steps"].get<int>());
  for (const char* key : kTimeKeys) run.time_ms[key] = j["time_ms_per_step"][key].get<double>() * steps;
  run.wall_s = j["wall_s"].get<double>();
  run.jobs = j["jobs"].get<int>();
  return run;
}

absl::StatusOr<EvalRun> MergeEvalRuns(const std::vector<std::pair<std::string, EvalRun>>& shards) {
  if (shards.empty()) return absl::InvalidArgumentError("no eval JSON to merge");
  const auto& [first_path, first] = shards.front();
  const int n = first.shard.count;
  if (static_cast<int>(shards.size()) != n) {
    return absl::InvalidArgumentError(absl::StrCat(first_path, " is shard ", first.shard.index, "/", n, ": ",
                                                   n, " files make the evaluation, ", shards.size(),
                                                   " given"));
  }
  EvalRun merged;
  merged.settings = first.settings;
  merged.selected_tasks = first.selected_tasks;
  std::vector<std::string> seen(static_cast<size_t>(n));
  for (const auto& [path, run] : shards) {
    if (run.settings != first.settings) return SettingsDiffer(run.settings, path, first.settings, first_path);
    if (run.shard.count != n || run.selected_tasks != first.selected_tasks) {
      return absl::InvalidArgumentError(absl::StrCat(
          path, " is shard ", run.shard.index, "/", run.shard.count, " of ", run.selected_tasks,
          " tasks but ", first_path, " is of ", n, " shards of ", first.selected_tasks, " tasks"));
    }
    std::string& other = seen[static_cast<size_t>(run.shard.index)];
    if (!other.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, " and ", other, " are both shard ", run.shard.index, "/", n));
    }
    other = path;
    if (absl::Status s = CheckShardTasks(run, path); !s.ok()) return s;
    for (const nlohmann::json& d : run.episodes) merged.episodes.push_back(d);
    for (const auto& [key, ms] : run.time_ms) merged.time_ms[key] += ms;
    merged.wall_s = std::max(merged.wall_s, run.wall_s);
    merged.jobs += run.jobs;
  }
  // the selection's order: by task, then annotation
  std::stable_sort(merged.episodes.begin(), merged.episodes.end(),
                   [](const nlohmann::json& a, const nlohmann::json& b) {
                     return std::make_pair(a["task_index"].get<int>(), a["annotation"].get<int>()) <
                            std::make_pair(b["task_index"].get<int>(), b["annotation"].get<int>());
                   });
  return merged;
}

}  // namespace embert::client
