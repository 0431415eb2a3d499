// ALFRED import: traj_data.json parsing, ids, layouts and scene rebuilding.
#include "embert/sim/alfred.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "embert/sim/episode.h"

namespace embert::sim {
namespace {

using ::testing::HasSubstr;

constexpr const char* kTraj = R"({"task_id": "t1", "task_type": "pick_heat_then_place_in_recep",
 "pddl_params": {"object_target": "Apple", "parent_target": "CounterTop", "toggle_target": "",
                 "mrecep_target": "", "object_sliced": false},
 "scene": {"scene_num": 1,
   "init_action": {"action": "TeleportFull", "x": 0.25, "y": 0.9, "z": -1.0, "rotation": 180, "horizon": 30},
   "object_poses": [{"objectName": "Apple_ab", "position": {"x": 0.5, "y": 0.97, "z": -1.6},
                     "rotation": {"x": 0, "y": 90, "z": 0}}],
   "object_toggles": [], "dirty_and_empty": false},
 "plan": {"high_pddl": [], "low_actions": [
   {"api_action": {"action": "MoveAhead"}, "discrete_action": {"action": "MoveAhead_25"}, "high_idx": 0},
   {"api_action": {"action": "PickupObject", "objectId": "Apple|+00.50|+00.97|-01.60"}, "high_idx": 1},
   {"api_action": {"action": "PutObject", "objectId": "Apple|+00.50|+00.97|-01.60",
                   "receptacleObjectId": "CounterTop|+00.69|+00.95|-02.48"}, "high_idx": 2}]},
 "turk_annotations": {"anns": [{"task_desc": "Heat an apple.", "high_descs": ["Go.", "Take it."]}]}})";

TEST(TrajDataTest, ParsesTheFieldsItUses) {
  auto t = ParseTrajData(kTraj);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->task_type, "pick_heat_then_place_in_recep");
  EXPECT_EQ(t->object_target, "Apple");
  EXPECT_EQ(t->scene_num, 1);
  EXPECT_DOUBLE_EQ(t->init_z, -1.0);
  ASSERT_EQ(t->object_poses.size(), 1u);
  EXPECT_DOUBLE_EQ(t->object_poses[0].yaw, 90.0);
  ASSERT_EQ(t->low_actions.size(), 3u);
  EXPECT_EQ(t->low_actions[2].receptacle_id, "CounterTop|+00.69|+00.95|-02.48");
  EXPECT_EQ(t->low_actions[2].high_idx, 2);
  EXPECT_EQ(t->goal, "Heat an apple.");
  EXPECT_EQ(t->instructions.size(), 2u);
}

TEST(TrajDataTest, ErrorsNameTheField) {
  EXPECT_THAT(std::string(ParseTrajData("{").status().message()), HasSubstr("not valid JSON"));
  EXPECT_THAT(std::string(ParseTrajData("{}").status().message()), HasSubstr("task_type"));
  std::string bad = kTraj;
  bad.replace(bad.find("\"scene_num\": 1"), 14, "\"scene_num\": \"x\"");
  EXPECT_THAT(std::string(ParseTrajData(bad).status().message()), HasSubstr("scene.scene_num"));
  std::string nan = kTraj;
  nan.replace(nan.find("\"x\": 0.25"), 9, "\"x\": 1e300");
  EXPECT_THAT(std::string(ParseTrajData(nan).status().message()), HasSubstr("init_action.x"));
}

TEST(AlfredIdTest, SplitsIds) {
  auto a = ParseAlfredId("Apple|-00.14|+00.96|+02.93");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->type, "Apple");
  EXPECT_DOUBLE_EQ(a->position.z, 2.93);
  auto s = ParseAlfredId("Apple|-04.27|+00.84|+03.10|AppleSliced_2");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->type, "AppleSliced");
  EXPECT_EQ(s->base, "Apple|-04.27|+00.84|+03.10");
  auto b = ParseAlfredId("Sink|-01.90|+00.97|-01.50|SinkBasin");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->type, "SinkBasin");
  EXPECT_FALSE(ParseAlfredId("Apple|1|2").ok());
  EXPECT_FALSE(ParseAlfredId("Apple|a|b|c").ok());
}

TEST(AlfredSceneTest, RebuildsFloorPlan1) {
  auto layout = ReadAlfredLayout(EMBERT_ALFRED_DIR, 1);
  ASSERT_TRUE(layout.ok()) << layout.status();
  EXPECT_EQ(layout->reachable.size(), 129u);
  EXPECT_FALSE(layout->receptacles.empty());
  auto t = ParseTrajData(kTraj);
  ASSERT_TRUE(t.ok());
  AlfredImportStats stats;
  auto ep = BuildAlfredEpisode(*t, *layout, "test", &stats);
  ASSERT_TRUE(ep.ok()) << ep.status();
  EXPECT_EQ(ep->task.type, TaskType::kPickHeatThenPlaceInRecep);
  EXPECT_EQ(ep->task.object, ObjectClass::kApple);
  EXPECT_EQ(ep->scene.agent.yaw, 180);
  EXPECT_EQ(ep->scene.agent.cell, (GridCell{1, -4}));
  ASSERT_EQ(ep->expert.size(), 3u);
  EXPECT_EQ(ep->expert[2].type, ActionType::kPutObject);
  EXPECT_EQ(ep->expert[2].target_id, "CounterTop|+00.69|+00.95|-02.48");
  EXPECT_EQ(ep->expert[1].subgoal, 1);
  auto world = World::Create(ep->scene);
  ASSERT_TRUE(world.ok()) << world.status();
  const Object* apple = (*world)->Get((*world)->FindById(ep->expert[1].target_id));
  ASSERT_NE(apple, nullptr);
  EXPECT_EQ(apple->cls, ObjectClass::kApple);
  EXPECT_TRUE(apple->dirty());
  EXPECT_EQ(ep->goal, "Heat an apple.");
}

TEST(AlfredSceneTest, MissingLayoutIsAnError) {
  EXPECT_FALSE(ReadAlfredLayout(EMBERT_ALFRED_DIR, 99999).ok());
  EXPECT_FALSE(AlfredSource::Create(EMBERT_ALFRED_DIR, "no_such_split").ok());
}

}  // namespace
}  // namespace embert::sim
