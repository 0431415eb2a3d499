// The eval JSON from episodes alone (client/eval_report.h): --shard values, and
// shards merged into what one run writes, or refused naming why. No daemons.
#include "embert/client/eval_report.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace embert::client {
namespace {

// task t, annotation a: a made-up outcome that differs from task to task
EpisodeRunResult Outcome(int t, int a) {
  EpisodeRunResult r;
  r.task = absl::StrCat("valid_seen/task-", t);
  r.annotation = a;
  r.task_type = t % 2 == 0 ? "pick_and_place_simple" : "look_at_obj_in_light";
  r.success = (t + a) % 3 == 0;
  r.gc_met = t % 3;
  r.gc_total = 3;
  r.steps = 10 + t;
  r.expert_steps = 8 + a;
  r.failures = t % 4;
  r.end_reason = r.success ? "stop" : "max_steps";
  r.plw_success = r.success ? 0.8 : 0;
  r.plw_gc = r.gc_met / 3.0 * 0.8;
  r.acts = r.steps + 1;
  r.revisions = {{"obstacle", t}};
  r.revision_details = {{"obstacle:other_action", t}};
  r.failed_actions = {{"MoveAhead blocked", r.failures}};
  r.time.sim_world_ms = 5.0 * r.acts;
  r.time.model_ms = 2.0 * r.acts;
  r.time.agent_server_ms = 3.0 * r.acts;
  return r;
}

// the run over tasks 0..tasks-1 (two annotations each) that shard `shard` holds; task 3 failed
EvalRun ShardRun(EvalShard shard, int tasks = 5) {
  EvalRun run;
  run.settings = {{"split", "valid_seen"},
                  {"agent", "model"},
                  {"policy", "embert"},
                  {"annotations", "all"},
                  {"selection", {{"limit", 0}, {"stride", 1}}}};
  run.shard = shard;
  run.selected_tasks = tasks;
  TimeSplit time;
  for (int t = shard.index; t < tasks; t += shard.count) {
    for (int a = 0; a < 2; ++a) {
      if (t == 3 && a == 1) {
        run.episodes.push_back(EpisodeErrorJson(t, "valid_seen/task-3", a, "embert-sim: gone"));
        continue;
      }
      EpisodeRunResult r = Outcome(t, a);
      run.episodes.push_back(EpisodeJson(t, r));
      time.sim_world_ms += r.time.sim_world_ms;
      time.model_ms += r.time.model_ms;
      time.agent_server_ms += r.time.agent_server_ms;
    }
  }
  run.time_ms = TimeTotals(time);
  run.wall_s = 10 + shard.index;
  run.jobs = 2;
  return run;
}

absl::StatusOr<EvalRun> RoundTrip(const EvalRun& run, const std::string& path) {
  return EvalRunFromJson(EvalJson(run), path);
}

TEST(ParseEvalShard, TakesIOverNWithinBounds) {
  auto s = ParseEvalShard("3/4");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->index, 3);
  EXPECT_EQ(s->count, 4);
  EXPECT_TRUE(ParseEvalShard("0/1").ok());
  EXPECT_TRUE(ParseEvalShard("4095/4096").ok());
  for (const char* bad : {"4/4", "0/0", "-1/2", "1", "1/2/3", "0/4097", "x/2", ""}) {
    auto r = ParseEvalShard(bad);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(r.status().message(),
              "--shard = \"" + std::string(bad) + "\" is not I/N with 0 <= I < N <= 4096 (e.g. 0/4)");
  }
}

TEST(EvalJson, SumsTheEpisodes) {
  const nlohmann::json j = EvalJson(ShardRun({0, 1}));
  EXPECT_EQ(j["tasks"], 5);
  EXPECT_EQ(j["episodes"], 9);
  EXPECT_EQ(j["errors"], 1);
  EXPECT_EQ(j["revisions"]["obstacle"], 2 * (0 + 1 + 2 + 4) + 3);
  int episodes = 0;
  for (const auto& [type, row] : j["by_task_type"].items()) episodes += row["episodes"].get<int>();
  EXPECT_EQ(episodes, 9);
  EXPECT_DOUBLE_EQ(j["time_ms_per_step"]["simulator"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(j["time_ms_per_step"]["embertd_other"].get<double>(), 1.0);
}

TEST(MergeEvalRuns, ShardsMergeIntoTheWholeRun) {
  nlohmann::json whole = EvalJson(ShardRun({0, 1}));
  std::vector<std::pair<std::string, EvalRun>> shards;
  for (int i : {2, 0, 1}) {
    auto run = RoundTrip(ShardRun({i, 3}), absl::StrCat("s", i, ".json"));
    ASSERT_TRUE(run.ok()) << run.status();
    shards.emplace_back(absl::StrCat("s", i, ".json"), *run);
  }
  auto merged = MergeEvalRuns(shards);
  ASSERT_TRUE(merged.ok()) << merged.status();
  nlohmann::json j = EvalJson(*merged);
  EXPECT_EQ(j["wall_s"], 12);  // the longest shard
  EXPECT_EQ(j["jobs"], 6);     // all of them
  for (const char* key : {"simulator", "model", "embertd_other", "rpc_client"}) {
    EXPECT_NEAR(j["time_ms_per_step"][key].get<double>(), whole["time_ms_per_step"][key].get<double>(), 1e-9)
        << key;
  }
  for (const char* key : {"wall_s", "steps_per_s", "jobs", "time_ms_per_step"}) {
    j.erase(key);
    whole.erase(key);
  }
  EXPECT_EQ(j, whole);
}

TEST(MergeEvalRuns, RefusesWhatIsNotOneEvaluation) {
  auto merge = [](std::vector<EvalRun> runs) {
    std::vector<std::pair<std::string, EvalRun>> shards;
    for (size_t i = 0; i < runs.size(); ++i) shards.emplace_back(absl::StrCat("f", i), runs[i]);
    return MergeEvalRuns(shards).status();
  };
  EXPECT_EQ(merge({ShardRun({0, 2})}).message(), "f0 is shard 0/2: 2 files make the evaluation, 1 given");
  EXPECT_EQ(merge({ShardRun({0, 2}), ShardRun({0, 2})}).message(), "f1 and f0 are both shard 0/2");
  EXPECT_EQ(merge({ShardRun({0, 2}), ShardRun({1, 2}, 6)}).message(),
            "f1 is shard 1/2 of 6 tasks but f0 is of 2 shards of 5 tasks");
  EvalRun other = ShardRun({1, 2});
  other.settings["policy"] = "guided";
  EXPECT_EQ(merge({ShardRun({0, 2}), other}).message(),
            "f1: policy = \"guided\" but f0 has \"embert\"; shards of one evaluation share their settings");
  EvalRun lacking = ShardRun({1, 2});
  lacking.episodes.erase(lacking.episodes.begin());  // task 1, annotation 0; annotation 1 stays
  EXPECT_TRUE(merge({ShardRun({0, 2}), lacking}).ok());
  lacking.episodes.erase(lacking.episodes.begin());
  EXPECT_EQ(merge({ShardRun({0, 2}), lacking}).message(),
            "f1 (shard 1/2) lacks task_index 1 of the 5 selected");
  EvalRun foreign = ShardRun({1, 2});
  foreign.episodes.push_back(EpisodeJson(2, Outcome(2, 0)));
  EXPECT_EQ(merge({ShardRun({0, 2}), foreign}).message(),
            "f1 (shard 1/2) holds task_index 2, which is not its shard's");
  EXPECT_EQ(merge({}).message(), "no eval JSON to merge");
}

TEST(EvalRunFromJson, NamesTheFileAndTheField) {
  nlohmann::json j = EvalJson(ShardRun({0, 1}));
  j.erase("selected_tasks");
  EXPECT_EQ(EvalRunFromJson(j, "a.json").status().message(),
            "a.json: selected_tasks is missing or not an integer");
  j = EvalJson(ShardRun({0, 1}));
  j["episodes_detail"][0].erase("task_index");
  EXPECT_EQ(EvalRunFromJson(j, "a.json").status().message(),
            "a.json: episodes_detail[]: task_index is missing or not an integer");
  EXPECT_EQ(EvalRunFromJson(nlohmann::json::array(), "b.json").status().message(),
            "b.json: split is missing or not a string");
}

}  // namespace
}  // namespace embert::client
