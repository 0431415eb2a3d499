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

// the development split is every 31st trajectory of train's sorted list, from the first
TEST(DevSplitTest, IsAFixedCutOfTrain) {
  auto train = AlfredSource::Create(EMBERT_ALFRED_DIR, "train");
  auto dev = AlfredSource::Create(EMBERT_ALFRED_DIR, kDevSplit);
  ASSERT_TRUE(train.ok() && dev.ok()) << train.status() << dev.status();
  ASSERT_EQ((*train)->size(), 6574);
  ASSERT_EQ((*dev)->size(), 213);
  EXPECT_EQ((*dev)->split(), "dev");
  EXPECT_EQ((*dev)->folder(), "train");
  EXPECT_EQ((*train)->folder(), "train");
  for (int k = 0; k < (*dev)->size(); ++k) ASSERT_EQ((*dev)->path(k), (*train)->path(31 * k)) << k;
  const std::string under = std::string(EMBERT_ALFRED_DIR) + "/json_2.1.0/train/";
  EXPECT_EQ((*dev)->path(0), under +
                                 "look_at_obj_in_light-AlarmClock-None-DeskLamp-301/"
                                 "trial_T20190907_174127_043461/traj_data.json");
  EXPECT_EQ((*dev)->path(1), under +
                                 "look_at_obj_in_light-AlarmClock-None-DeskLamp-320/"
                                 "trial_T20190908_082405_485362/traj_data.json");
  EXPECT_EQ((*dev)->path(212), under +
                                   "pick_two_obj_and_place-WineBottle-None-GarbageCan-1/"
                                   "trial_T20190906_200307_446636/traj_data.json");
  EXPECT_TRUE(InDevSplit(0) && InDevSplit(31) && InDevSplit(6572));
  EXPECT_FALSE(InDevSplit(1) || InDevSplit(30) || InDevSplit(93 + 3));
  // loaded like any trajectory, named by its train folders
  auto ep = (*dev)->Load(1);
  ASSERT_TRUE(ep.ok()) << ep.status();
  EXPECT_EQ(ep->name, "look_at_obj_in_light-AlarmClock-None-DeskLamp-320/trial_T20190908_082405_485362");
}

}  // namespace
}  // namespace embert::sim
