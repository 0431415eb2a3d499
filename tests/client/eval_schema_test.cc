// The eval JSON's keys are the ones docs/api.md ("Client outputs") lists:
// the top level, a row, an episode and a failed episode, and the time split.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "embert/client/eval_report.h"

namespace embert::client {
namespace {

std::set<std::string> Keys(const nlohmann::json& j) {
  std::set<std::string> out;
  for (const auto& [k, v] : j.items()) out.insert(k);
  return out;
}

EvalRun OneOfEach() {
  EvalRun run;
  run.settings = {{"split", "valid_seen"},
                  {"agent", "model"},
                  {"policy", "embert"},
                  {"annotations", "first"},
                  {"selection",
                   {{"task_type", ""},
                    {"offset", 0},
                    {"stride", 1},
                    {"limit", 0},
                    {"max_steps", 0},
                    {"max_failures", 0},
                    {"policy_options", nlohmann::json::object()}}}};
  run.selected_tasks = 2;
  EpisodeRunResult r;
  r.task = "valid_seen/a";
  r.task_type = "pick_and_place_simple";
  r.success = true;
  r.gc_met = r.gc_total = 1;
  r.steps = r.expert_steps = 4;
  r.acts = 5;
  r.end_reason = "stop";
  r.plw_success = r.plw_gc = 1;
  run.episodes.push_back(EpisodeJson(0, r));
  run.episodes.push_back(EpisodeErrorJson(1, "valid_seen/b", 0, "embert-sim: gone"));
  run.time_ms = TimeTotals(r.time);
  return run;
}

TEST(EvalJsonSchema, HasTheDocumentedKeys) {
  const nlohmann::json j = EvalJson(OneOfEach());
  EXPECT_EQ(Keys(j),
            (std::set<std::string>{
                "split",        "agent",           "policy",         "annotations", "selection",
                "shard",        "selected_tasks",  "tasks",          "episodes",    "errors",
                "success_rate", "gc_rate",         "plw_sr",         "plw_gc",      "mean_steps",
                "by_task_type", "episodes_detail", "failed_actions", "revisions",   "revision_details",
                "steps",        "wall_s",          "steps_per_s",    "jobs",        "time_ms_per_step"}));
  EXPECT_EQ(Keys(j["shard"]), (std::set<std::string>{"index", "count"}));
  EXPECT_EQ(Keys(j["selection"]), (std::set<std::string>{"task_type", "offset", "stride", "limit",
                                                         "max_steps", "max_failures", "policy_options"}));
  ASSERT_TRUE(j["by_task_type"].contains("pick_and_place_simple"));
  EXPECT_EQ(Keys(j["by_task_type"]["pick_and_place_simple"]),
            (std::set<std::string>{"episodes", "success_rate", "gc_rate", "plw_sr", "plw_gc", "mean_steps"}));
  EXPECT_EQ(Keys(j["time_ms_per_step"]),
            (std::set<std::string>{"simulator", "rendering_perception", "render_queue", "model",
                                   "embertd_other", "rpc_client"}));
  ASSERT_EQ(j["episodes_detail"].size(), 2u);
  EXPECT_EQ(
      Keys(j["episodes_detail"][0]),
      (std::set<std::string>{"task_index", "task", "annotation", "task_type", "success", "gc_met", "gc_total",
                             "steps", "expert_steps", "failures", "end_reason", "plw_success", "plw_gc",
                             "acts", "revisions", "revision_details", "failed_actions"}));
  EXPECT_EQ(Keys(j["episodes_detail"][1]),
            (std::set<std::string>{"task_index", "task", "annotation", "error"}));
}

TEST(EvalJsonSchema, AFailedEpisodeCountsAsAnErrorNotAnEpisode) {
  const nlohmann::json j = EvalJson(OneOfEach());
  EXPECT_EQ(j["tasks"], 2);
  EXPECT_EQ(j["episodes"], 1);
  EXPECT_EQ(j["errors"], 1);
  // the rates are over the episodes that ran
  for (const char* k : {"success_rate", "gc_rate", "plw_sr", "plw_gc"})
    EXPECT_DOUBLE_EQ(j[k].get<double>(), 1.0) << k;
  EXPECT_DOUBLE_EQ(j["mean_steps"].get<double>(), 4.0);
}

}  // namespace
}  // namespace embert::client
