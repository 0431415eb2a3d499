// Which episodes `embert eval` runs (client/eval_select.h): offset, stride,
// limit, shards and annotations over a made-up task list. No daemons.
#include "embert/client/eval_select.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"

namespace embert::client {
namespace {

// tasks "valid_seen/t<i>", task i with i % 3 + 1 annotations
v1::ListTasksResponse Listed(int n) {
  v1::ListTasksResponse listed;
  for (int i = 0; i < n; ++i) {
    v1::TaskInfo* t = listed.add_tasks();
    t->mutable_ref()->set_alfred(absl::StrCat("valid_seen/t", i));
    t->set_num_annotations(static_cast<uint32_t>(i % 3 + 1));
  }
  return listed;
}

// "task:annotation@index" of each item
std::vector<std::string> Names(const std::vector<EvalItem>& items) {
  std::vector<std::string> out;
  out.reserve(items.size());
  for (const EvalItem& i : items) out.push_back(absl::StrCat(i.task, ":", i.annotation, "@", i.task_index));
  return out;
}

TEST(SelectItems, EveryAnnotationOfEveryTaskByDefault) {
  int selected = -1;
  const std::vector<EvalItem> items = SelectItems({}, {}, Listed(3), &selected);
  EXPECT_EQ(selected, 3);
  EXPECT_EQ(Names(items),
            (std::vector<std::string>{"valid_seen/t0:0@0", "valid_seen/t1:0@1", "valid_seen/t1:1@1",
                                      "valid_seen/t2:0@2", "valid_seen/t2:1@2", "valid_seen/t2:2@2"}));
}

TEST(SelectItems, OffsetStrideLimitThenTheFirstAnnotation) {
  EvalSelection s;
  s.offset = 1;
  s.stride = 3;
  s.limit = 3;
  s.first_annotation = true;
  int selected = -1;
  // tasks 1, 4, 7 (10 is past the limit)
  EXPECT_EQ(Names(SelectItems(s, {}, Listed(12), &selected)),
            (std::vector<std::string>{"valid_seen/t1:0@0", "valid_seen/t4:0@1", "valid_seen/t7:0@2"}));
  EXPECT_EQ(selected, 3);
  s.offset = 20;  // past the end
  EXPECT_TRUE(SelectItems(s, {}, Listed(12), &selected).empty());
  EXPECT_EQ(selected, 0);
}

TEST(SelectItems, ShardsSplitTheSelectionAndCountItWhole) {
  EvalSelection s;
  s.first_annotation = true;
  std::vector<std::string> all;
  for (int i = 0; i < 3; ++i) {
    int selected = -1;
    for (const std::string& n : Names(SelectItems(s, {i, 3}, Listed(7), &selected))) all.push_back(n);
    EXPECT_EQ(selected, 7) << i;  // the whole selection, whichever shard
  }
  // shard 0: tasks 0, 3, 6; shard 1: 1, 4; shard 2: 2, 5; with their places in the selection
  EXPECT_EQ(all, (std::vector<std::string>{"valid_seen/t0:0@0", "valid_seen/t3:0@3", "valid_seen/t6:0@6",
                                           "valid_seen/t1:0@1", "valid_seen/t4:0@4", "valid_seen/t2:0@2",
                                           "valid_seen/t5:0@5"}));
}

TEST(SelectItems, ATaskWithoutAnnotationsRunsTheFirst) {
  v1::ListTasksResponse listed;
  listed.add_tasks()->mutable_ref()->set_alfred("train/x");
  int selected = 0;
  EXPECT_EQ(Names(SelectItems({}, {}, listed, &selected)), (std::vector<std::string>{"train/x:0@0"}));
}

TEST(TaskRefString, AlfredPathOrGeneratedSplitAndSeed) {
  v1::TaskRef ref;
  ref.set_alfred("valid_seen/a/trial_1");
  EXPECT_EQ(TaskRefString(ref), "valid_seen/a/trial_1");
  ref.mutable_generated()->set_split("valid_unseen");
  ref.mutable_generated()->set_seed(18446744073709551615ull);
  EXPECT_EQ(TaskRefString(ref), "generated/valid_unseen/18446744073709551615");
}

}  // namespace
}  // namespace embert::client
