// Language templates: class words, and directions that follow the geometry.
#include "embert/sim/procgen/language.h"

#include <string>

#include "embert/sim/procgen/generate.h"
#include "gtest/gtest.h"

namespace embert::sim::procgen {
namespace {

using C = ObjectClass;

bool StartsWith(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

TEST(Language, ClassWords) {
  EXPECT_EQ(ClassWord(C::kCounterTop), "counter");
  EXPECT_EQ(ClassWord(C::kSinkBasin), "sink");
  EXPECT_EQ(ClassWord(C::kAlarmClock), "alarm clock");
  EXPECT_EQ(ClassWord(C::kDeskLamp), "desk lamp");
  EXPECT_EQ(ClassWord(C::kAppleSliced), "slice of apple");
  EXPECT_EQ(ClassWord(C::kStoveBurner), "stove");
}

TEST(Language, FirstTurnOfEveryWalkIsTheExpertsFirstTurn) {
  auto tasks = GenerateTasks(Split::kTrain, 140, 17);
  ASSERT_TRUE(tasks.ok());
  int checked = 0;
  for (const GeneratedTask& t : *tasks) {
    for (size_t i = 0; i < t.expert.high.size(); ++i) {
      if (t.expert.high[i].type != SubgoalType::kGotoLocation) continue;
      int turn = 0, pending = 0;
      bool moved = false;
      std::string later;  // the first turn between two moves
      for (const LowAction& a : t.expert.low) {
        if (a.high_idx != static_cast<int>(i)) continue;
        if (a.type == ActionType::kMoveAhead) {
          if (moved && later.empty() && pending % 4 != 0) {
            later = pending % 4 == 1   ? "then turn right"
                    : pending % 4 == 3 ? "then turn left"
                                       : "then turn around";
          }
          moved = true;
          pending = 0;
        }
        const int r = a.type == ActionType::kRotateLeft ? 3 : a.type == ActionType::kRotateRight ? 1 : 0;
        (moved ? pending : turn) += r;
      }
      const std::string want = turn % 4 == 1   ? "Turn right"
                               : turn % 4 == 3 ? "Turn left"
                               : turn % 4 == 2 ? "Turn around"
                                               : "";
      for (const Annotation& a : t.annotations) {
        const std::string& d = a.high_descs[i];
        if (want.empty()) {
          EXPECT_FALSE(StartsWith(d, "Turn")) << d;
        } else {
          EXPECT_TRUE(StartsWith(d, want)) << d << " (expected " << want << ")";
        }
        if (!later.empty()) {
          EXPECT_NE(d.find(later), std::string::npos) << d << " (expected " << later << ")";
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 300);
}

// a counter with a fridge east of it; the agent ends facing north or south
TEST(Language, RelationsAreSeenFromTheAgentsPose) {
  SceneSpec scene;
  scene.name = "relations";
  for (int x = -4; x <= 8; ++x) {
    for (int z = -6; z <= -2; ++z) scene.reachable.push_back({x, z});
  }
  ObjectSpec counter;
  counter.cls = C::kCounterTop;
  counter.id = "CounterTop|1";
  counter.center = {0.0, 0.45, 0.0};
  counter.extents = {1.0, 0.9, 0.6};
  ObjectSpec fridge = counter;
  fridge.cls = C::kFridge;
  fridge.id = "Fridge|1";
  fridge.center = {1.2, 0.9, 0.0};
  scene.objects = {counter, fridge};
  for (int yaw : {0, 180}) {
    ExpertPlan plan;
    Subgoal go;
    go.type = SubgoalType::kGotoLocation;
    go.args = {C::kCounterTop};
    go.place_id = counter.id;
    go.end = {{0, -3}, yaw, 30};
    plan.high = {go, Subgoal{}};
    plan.low = {{ActionType::kMoveAhead, "", "", 0}};
    TaskSpec task;
    task.object = C::kApple;
    task.parent = C::kCounterTop;
    int with_relation = 0;
    for (const Annotation& a : DescribeTask(scene, task, plan, 1, 40)) {
      const std::string& d = a.high_descs[0];
      if (d.find("of the fridge") == std::string::npos) continue;
      ++with_relation;
      // facing +z the fridge (at +x) is on the right: the counter is to its left
      const std::string want =
          yaw == 0 ? "counter to the left of the fridge" : "counter to the right of the fridge";
      EXPECT_NE(d.find(want), std::string::npos) << d;
    }
    EXPECT_GT(with_relation, 10);
  }
}

}  // namespace
}  // namespace embert::sim::procgen
