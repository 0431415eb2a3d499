// The results of `embert eval` as its JSON holds them (docs/api.md, "Client
// outputs"), aggregated from the episodes' entries alone, so that `embert
// eval-merge` turns the JSONs of the shards of one evaluation into the JSON one
// run over the whole selection writes.
//
//   EvalRun run;                         // settings, shard, selected_tasks
//   run.episodes.push_back(EpisodeJson(task_index, result));
//   nlohmann::json j = EvalJson(run);    // what --json writes
//   PrintEvalReport(j, stdout);          // the table
#ifndef EMBERT_CLIENT_EVAL_REPORT_H_
#define EMBERT_CLIENT_EVAL_REPORT_H_

#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/client/episode_runner.h"
#include "nlohmann/json.hpp"

namespace embert::client {

// The tasks of an evaluation's selection (after --offset, --stride, --limit)
// one shard runs: the i-th selected task when i % count == index.
struct EvalShard {
  int index = 0;
  int count = 1;
};
inline constexpr int kMaxEvalShards = 4096;

// "I/N" with 0 <= I < N <= kMaxEvalShards; INVALID_ARGUMENT naming the value
// and the bounds otherwise.
absl::StatusOr<EvalShard> ParseEvalShard(const std::string& text);

// One evaluation, or one shard of it.
struct EvalRun {
  // What shards of one evaluation share: "split", "agent", "policy",
  // "annotations" and "selection" (task_type, offset, stride, limit,
  // max_steps, max_failures, policy_options).
  nlohmann::json settings = nlohmann::json::object();
  EvalShard shard;
  int selected_tasks = 0;  // in the whole selection, every shard's
  // episodes_detail entries (EpisodeJson, EpisodeErrorJson), in the selection's order
  nlohmann::json episodes = nlohmann::json::array();
  // milliseconds summed over the episodes, by time_ms_per_step key
  std::map<std::string, double> time_ms;
  double wall_s = 0;
  int jobs = 0;
};

// What an episode came to: task, annotation, task_type, success, gc_met,
// gc_total, steps, expert_steps, failures, end_reason (also the head of a
// recording's trajectory.json).
nlohmann::json EpisodeOutcomeJson(const EpisodeRunResult& r);

// The episodes_detail entry of a finished episode, or of one that failed.
nlohmann::json EpisodeJson(int task_index, const EpisodeRunResult& r);
nlohmann::json EpisodeErrorJson(int task_index, const std::string& task, int annotation,
                                const std::string& error);

// The six time_ms_per_step totals of one episode's TimeSplit.
std::map<std::string, double> TimeTotals(const TimeSplit& t);

// The JSON of `run`: the rows by task type and overall, failed actions and
// revisions, all summed from run.episodes.
nlohmann::json EvalJson(const EvalRun& run);

// The table and the summary lines of `embert eval`, from its JSON.
void PrintEvalReport(const nlohmann::json& j, FILE* out);

// The run an eval JSON describes; INVALID_ARGUMENT naming `path` and the
// field when it is not one.
absl::StatusOr<EvalRun> EvalRunFromJson(const nlohmann::json& j, const std::string& path);

// The one run of the shards (path, run): INVALID_ARGUMENT naming the files
// unless they share their settings and shard count N, are the N distinct
// shards, and each holds every task of its shard and no other. Its episodes
// are in the selection's order, its wall_s the longest shard's and its jobs
// the shards' sum.
absl::StatusOr<EvalRun> MergeEvalRuns(const std::vector<std::pair<std::string, EvalRun>>& shards);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_EVAL_REPORT_H_
