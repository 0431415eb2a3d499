// End-to-end generation: every task type, determinism, JSON round trip,
// held-out layouts, and experts replayed through the core's World.
#include "embert/sim/procgen/generate.h"

#include <chrono>
#include <cstdio>
#include <set>
#include <string>

#include "embert/sim/alfred.h"
#include "embert/sim/procgen/language.h"
#include "embert/sim/replay.h"
#include "gtest/gtest.h"

namespace embert::sim::procgen {
namespace {

bool Contains(const std::string& s, const std::string& w) { return s.find(w) != std::string::npos; }

TEST(Generate, EveryTaskTypeAndSlicedVariantsAppear) {
  auto tasks = GenerateTasks(Split::kTrain, 140, 3);
  ASSERT_TRUE(tasks.ok()) << tasks.status();
  std::set<int> types, sliced_types;
  for (const GeneratedTask& t : *tasks) {
    types.insert(static_cast<int>(t.task.type));
    if (t.task.sliced) sliced_types.insert(static_cast<int>(t.task.type));
    EXPECT_TRUE(t.task.Validate().ok());
  }
  EXPECT_EQ(types.size(), static_cast<size_t>(kNumTaskTypes));
  EXPECT_GE(sliced_types.size(), 3u);
}

TEST(Generate, SameSeedSameBytesOtherSeedOtherTasks) {
  for (int i = 0; i < 14; ++i) {
    auto a = GenerateTask(Split::kValidSeen, 11, i);
    auto b = GenerateTask(Split::kValidSeen, 11, i);
    auto c = GenerateTask(Split::kValidSeen, 12, i);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok());
    EXPECT_EQ(ToTrajJson(*a), ToTrajJson(*b));
    EXPECT_NE(ToTrajJson(*a), ToTrajJson(*c));
  }
  // a longer run extends a shorter one
  auto shortrun = GenerateTasks(Split::kTrain, 5, 2);
  auto longrun = GenerateTasks(Split::kTrain, 9, 2);
  ASSERT_TRUE(shortrun.ok() && longrun.ok());
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(ToTrajJson((*shortrun)[i]), ToTrajJson((*longrun)[i]));
  }
  EXPECT_FALSE(GenerateTasks(Split::kTrain, -1, 2).ok());
}

TEST(Generate, TrajJsonRoundTripsByteForByte) {
  for (int i = 0; i < 21; ++i) {
    auto t = GenerateTask(Split::kTrain, 4, i);
    ASSERT_TRUE(t.ok());
    const std::string json = ToTrajJson(*t);
    auto back = FromTrajJson(json);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(ToTrajJson(*back), json);
    EXPECT_EQ(back->Name(), t->Name());
  }
}

// the core's ALFRED reader takes the same files (it ignores the procgen block)
TEST(Generate, TheCoresTrajDataParserReadsGeneratedFiles) {
  for (int i = 0; i < 14; ++i) {
    auto t = GenerateTask(Split::kTrain, 6, i);
    ASSERT_TRUE(t.ok());
    auto a = ParseTrajData(ToTrajJson(*t));
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_EQ(a->task_type, TaskTypeName(t->task.type));
    EXPECT_EQ(a->object_target, ClassName(t->task.object));
    EXPECT_EQ(a->object_sliced, t->task.sliced);
    EXPECT_EQ(a->scene_num, LayoutNumber(t->layout));
    ASSERT_EQ(a->low_actions.size(), t->expert.low.size());
    for (size_t k = 0; k < a->low_actions.size(); ++k) {
      const LowAction& mine = t->expert.low[k];
      EXPECT_EQ(a->low_actions[k].action, ActionName(mine.type));
      EXPECT_EQ(a->low_actions[k].high_idx, mine.high_idx);
      if (mine.type == ActionType::kPutObject) {
        EXPECT_EQ(a->low_actions[k].receptacle_id, mine.object_id);
      } else {
        EXPECT_EQ(a->low_actions[k].object_id, mine.object_id);
      }
    }
    EXPECT_EQ(a->goal, t->annotations[0].task_desc);
    EXPECT_EQ(a->instructions, t->annotations[0].high_descs);
    EXPECT_EQ(a->init_rotation, t->scene.agent.yaw);
  }
}

TEST(Generate, TrajJsonReaderNamesTheBadField) {
  auto t = GenerateTask(Split::kTrain, 4, 0);
  ASSERT_TRUE(t.ok());
  std::string json = ToTrajJson(*t);
  EXPECT_FALSE(FromTrajJson("{").ok());
  EXPECT_FALSE(FromTrajJson("[]").ok());
  std::string bad = json;
  bad.replace(bad.find("\"task_type\": \""), 14, "\"task_type\": \"x");
  auto r = FromTrajJson(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(std::string(r.status().message()), "task_type"));
  bad = json;
  const size_t p = bad.find("\"objectId\": \"");
  ASSERT_NE(p, std::string::npos);
  bad.insert(p + 13, "Nope");
  r = FromTrajJson(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(std::string(r.status().message()), "objectId")) << r.status();
}

TEST(Generate, HeldOutLayoutsNeverAppearInTrainOrValidSeen) {
  for (Split s : {Split::kTrain, Split::kValidSeen, Split::kValidUnseen}) {
    auto tasks = GenerateTasks(s, 105, 21);
    ASSERT_TRUE(tasks.ok());
    for (const GeneratedTask& t : *tasks) {
      EXPECT_EQ(IsHeldOut(t.layout), s == Split::kValidUnseen) << SplitName(s) << " " << t.scene.name;
      EXPECT_TRUE(SplitAllowsLayout(s, t.layout));
      EXPECT_EQ(t.scene.name, LayoutName(t.layout));
    }
  }
}

TEST(Generate, PlansAreAlignedWithInstructions) {
  auto tasks = GenerateTasks(Split::kTrain, 70, 8);
  ASSERT_TRUE(tasks.ok());
  for (const GeneratedTask& t : *tasks) {
    const ExpertPlan& p = t.expert;
    ASSERT_FALSE(p.high.empty());
    EXPECT_EQ(p.high.back().type, SubgoalType::kNoOp);
    int prev = 0;
    std::vector<int> per(p.high.size(), 0);
    for (const LowAction& a : p.low) {
      EXPECT_GE(a.high_idx, prev);
      prev = a.high_idx;
      ++per[static_cast<size_t>(a.high_idx)];
    }
    for (size_t i = 0; i + 1 < p.high.size(); ++i) {
      EXPECT_GT(per[i], 0) << t.Name() << " subgoal " << i;
    }
    EXPECT_EQ(per.back(), 0);
    ASSERT_EQ(t.annotations.size(), 3u);
    for (const Annotation& a : t.annotations) {
      EXPECT_EQ(a.high_descs.size(), p.high.size() - 1);
    }
  }
}

TEST(Generate, InstructionsMentionTheRightObjects) {
  auto tasks = GenerateTasks(Split::kValidSeen, 140, 5);
  ASSERT_TRUE(tasks.ok());
  for (const GeneratedTask& t : *tasks) {
    for (const Annotation& a : t.annotations) {
      const std::string goal = a.task_desc;
      EXPECT_TRUE(Contains(goal, ClassWord(t.task.object))) << goal << " / " << t.Name();
      if (t.task.sliced) {
        EXPECT_TRUE(Contains(goal, "slice of")) << goal;
      }
      if (t.task.type == TaskType::kLookAtObjInLight) {
        EXPECT_TRUE(Contains(goal, ClassWord(t.task.toggle))) << goal;
      } else {
        EXPECT_TRUE(Contains(goal, ClassWord(t.task.parent))) << goal;
      }
      if (t.task.type == TaskType::kPickAndPlaceWithMovableRecep) {
        EXPECT_TRUE(Contains(goal, ClassWord(t.task.mrecep))) << goal;
      }
      for (size_t i = 0; i < a.high_descs.size(); ++i) {
        const Subgoal& g = t.expert.high[i];
        const std::string& d = a.high_descs[i];
        if (g.type == SubgoalType::kGotoLocation) continue;
        // the subgoal's object; a Put names its receptacle too
        EXPECT_TRUE(Contains(d, ClassWord(g.args[0])))
            << d << " / " << SubgoalName(g.type) << " " << ClassName(g.args[0]);
        if (g.type == SubgoalType::kPutObject) {
          EXPECT_TRUE(Contains(d, ClassWord(g.args[1]))) << d;
        }
      }
    }
  }
}

// the check of issue 4: experts on 2,000 generated tasks across all 7 types
// reach the goal in >= 99.5% when replayed, from their traj_data.json, by the core's replay
TEST(Generate, ExpertsReachTheGoalOnTwoThousandTasks) {
  const auto t0 = std::chrono::steady_clock::now();
  int ok = 0, total = 0;
  int by_type[kNumTaskTypes] = {};
  GenerateStats stats;
  for (Split s : {Split::kTrain, Split::kValidSeen, Split::kValidUnseen}) {
    const int n = s == Split::kTrain ? 1000 : 500;
    for (int i = 0; i < n; ++i) {
      auto t = GenerateTask(s, 2026, i, &stats);
      ASSERT_TRUE(t.ok()) << t.status();
      auto back = FromTrajJson(ToTrajJson(*t));
      ASSERT_TRUE(back.ok()) << back.status();
      const ReplayEpisodeResult r = ReplayExpert(ToReplayEpisode(*back));
      ++total;
      if (r.metrics.success) {
        ++ok;
        ++by_type[static_cast<int>(t->task.type)];
      } else {
        for (const ReplayFailure& f : r.failures) {
          ADD_FAILURE() << r.name << " step " << f.step << " " << f.action << ": " << f.reason;
        }
      }
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "procgen experts: %d / %d reach the goal (%.2f%%); tries %d, discarded %d (expert) + %d (sampler); "
      "%.1f s\n",
      ok, total, 100.0 * ok / total, stats.tries, stats.expert_failures, stats.sample_failures, secs);
  EXPECT_GE(ok, static_cast<int>(0.995 * total));
  for (int k = 0; k < kNumTaskTypes; ++k) {
    EXPECT_GT(by_type[k], 200) << TaskTypeName(static_cast<TaskType>(k));
  }
}

TEST(Generate, SpecsNameOneTaskOfTheirType) {
  for (int k = 0; k < kNumTaskTypes; ++k) {
    const TaskType type = static_cast<TaskType>(k);
    auto a = GenerateTaskFromSpec(Split::kValidSeen, 77, &type);
    auto b = GenerateTaskFromSpec(Split::kValidSeen, 77, &type);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->task.type, type);
    EXPECT_EQ(ToTrajJson(*a), ToTrajJson(*b));
  }
  auto any = GenerateTaskFromSpec(Split::kValidUnseen, 10, nullptr);
  ASSERT_TRUE(any.ok());
  EXPECT_EQ(static_cast<int>(any->task.type), 10 % kNumTaskTypes);
}

TEST(Generate, GeneratedSourceFeedsTheCoreReplay) {
  GeneratedSource source(Split::kValidUnseen, 14, 99);
  EXPECT_EQ(source.split(), "valid_unseen");
  EXPECT_EQ(source.size(), 14);
  const ReplayReport report = RunReplay(source);
  EXPECT_EQ(report.overall.episodes, 14);
  EXPECT_EQ(report.overall.success_rate, 1.0);
  EXPECT_TRUE(report.failures.empty());
  EXPECT_FALSE(source.Load(14).ok());
  auto e = source.Load(3);
  ASSERT_TRUE(e.ok());
  EXPECT_FALSE(e->goal.empty());
  EXPECT_FALSE(e->instructions.empty());
}

}  // namespace
}  // namespace embert::sim::procgen
