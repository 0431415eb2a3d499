#include "embert/policy/class_words.h"

#include <gtest/gtest.h>

namespace embert::policy {
namespace {

using Words = std::vector<std::string>;

TEST(ClassWordsTest, NameWordsSplitAtCapitalsAndKeepAcronyms) {
  EXPECT_EQ(ClassWords::NameWords("AlarmClock"), (Words{"alarm", "clock"}));
  EXPECT_EQ(ClassWords::NameWords("CD"), (Words{"cd"}));
  EXPECT_EQ(ClassWords::NameWords("TVStand"), (Words{"tv", "stand"}));
  EXPECT_EQ(ClassWords::NameWords("Glassbottle"), (Words{"glassbottle"}));
  EXPECT_EQ(ClassWords::NameWords("AppleSliced"), (Words{"apple", "sliced"}));
  EXPECT_EQ(ClassWords::NameWords("mug2"), (Words{"mug"}));
  EXPECT_TRUE(ClassWords::NameWords("").empty());
}

TEST(ClassWordsTest, TextWordsAreLowerCaseWithTheirSingulars) {
  ClassWords::WordSet w;
  ClassWords::AddTextWords("Put two Apples, the knives and potatoes on the shelves.", &w);
  for (const char* s :
       {"put", "two", "apples", "apple", "knives", "knife", "potatoes", "potato", "shelves", "the", "on"}) {
    EXPECT_TRUE(w.contains(s)) << s;
  }
  EXPECT_FALSE(w.contains("Apples"));
  EXPECT_FALSE(w.contains(","));
  ClassWords::WordSet b;
  ClassWords::AddTextWords("boxes, cherries", &b);
  EXPECT_TRUE(b.contains("box"));
  EXPECT_TRUE(b.contains("cherry"));
}

TEST(ClassWordsTest, OnlyTheInteractionsTargetClassesAreNamedForIt) {
  ClassWords cw(
      {"", "AlarmClock", "CounterTop", "Mug"},
      {{"PickupObject", {"AlarmClock", "Mug"}}, {"PutObject", {"CounterTop", "Mug"}}, {"OpenObject", {}}});
  EXPECT_TRUE(cw.has_targets("PickupObject"));
  EXPECT_TRUE(cw.has_targets("PutObject"));
  EXPECT_FALSE(cw.has_targets("OpenObject"));  // no class to ground it in
  EXPECT_FALSE(cw.has_targets("SliceObject"));
  ClassWords::WordSet w;
  ClassWords::AddTextWords("take the clock from the counter.", &w);
  EXPECT_TRUE(cw.Names("PickupObject", 1, w));    // "clock"
  EXPECT_FALSE(cw.Names("PickupObject", 2, w));   // named, but no pickup's target
  EXPECT_TRUE(cw.Names("PutObject", 2, w));       // "counter"
  EXPECT_FALSE(cw.Names("PickupObject", 3, w));   // not named
  EXPECT_FALSE(cw.Names("PickupObject", 0, w));   // the unnamed class
  EXPECT_FALSE(cw.Names("PickupObject", -1, w));  // a padded slot
  EXPECT_FALSE(cw.Names("PickupObject", 4, w));
  EXPECT_FALSE(cw.Names("SliceObject", 1, w));
  EXPECT_TRUE(cw.NamesAny("PickupObject", w));
  ClassWords::WordSet counter;
  ClassWords::AddTextWords("walk to the counter.", &counter);
  EXPECT_FALSE(cw.NamesAny("PickupObject", counter));
  EXPECT_TRUE(cw.NamesAny("PutObject", counter));
  EXPECT_FALSE(ClassWords({}, {{"PickupObject", {"Mug"}}}).has_targets("PickupObject"));
}

TEST(ClassWordsTest, NamesAnyCanLeaveOutAClassOrAnotherActionsTargets) {
  ClassWords cw({"", "Mug", "Cabinet", "DeskLamp", "Microwave", "Desk"},
                {{"PutObject", {"Mug", "Cabinet", "Microwave", "Desk"}},
                 {"ToggleObjectOn", {"DeskLamp", "Microwave"}}});
  ClassWords::WordSet mug, both, lamp, heat, desk;
  ClassWords::AddTextWords("look at a mug.", &mug);
  ClassWords::AddTextWords("put a mug in the cabinet.", &both);
  ClassWords::AddTextWords("examine a mug under the lamp.", &lamp);
  ClassWords::AddTextWords("put a mug heated in the microwave in the cabinet.", &heat);
  ClassWords::AddTextWords("put a mug on the desk.", &desk);
  EXPECT_TRUE(cw.NamesAny("PutObject", mug));
  EXPECT_FALSE(cw.NamesAny("PutObject", mug, 1));                             // the mug is the only one
  EXPECT_TRUE(cw.NamesAny("PutObject", both, 1));                             // the cabinet is left
  EXPECT_TRUE(cw.NamesAnyNotTargetOf("ToggleObjectOn", "PutObject", lamp));   // a lamp holds nothing
  EXPECT_FALSE(cw.NamesAnyNotTargetOf("ToggleObjectOn", "PutObject", heat));  // a microwave does
  EXPECT_FALSE(cw.NamesAnyNotTargetOf("ToggleObjectOn", "PutObject", both));
  EXPECT_FALSE(cw.NamesAnyNotTargetOf("ToggleObjectOn", "PutObject", desk));  // the desk, not its lamp
  EXPECT_TRUE(
      cw.NamesAnyNotTargetOf("ToggleObjectOn", "SliceObject", heat));  // no such action: none left out
}

TEST(ClassWordsTest, DestinationWordsLeaveOutWhereTheObjectComesFrom) {
  const auto words = [](std::string_view text) {
    ClassWords::WordSet w;
    ClassWords::AddDestinationWords(text, &w);
    return w;
  };
  const ClassWords::WordSet move = words("Move two books from the beds to the desk.");
  EXPECT_TRUE(move.contains("book"));
  EXPECT_TRUE(move.contains("desk"));
  EXPECT_FALSE(move.contains("bed"));
  EXPECT_FALSE(move.contains("beds"));
  EXPECT_FALSE(move.contains("from"));
  // a phrase ends at punctuation or at a word that says where the object goes
  const ClassWords::WordSet cool = words("Take the apple from the table, cool it and put it in the sink.");
  EXPECT_FALSE(cool.contains("table"));
  EXPECT_TRUE(cool.contains("cool"));
  EXPECT_TRUE(cool.contains("sink"));
  EXPECT_TRUE(words("Put the knife from the drawer in the sink").contains("sink"));
  EXPECT_FALSE(words("Put the knife from the drawer in the sink").contains("drawer"));
  // without "from" they are the text's words
  ClassWords::WordSet all;
  ClassWords::AddTextWords("Put two apples in the sink.", &all);
  EXPECT_EQ(words("Put two apples in the sink."), all);
}

TEST(ClassWordsTest, TheAnnotatorsOtherWordsNameTheClassToo) {
  ClassWords cw({"", "Fridge", "CounterTop", "Sofa", "Mug"},
                {{"PutObject", {"Fridge", "CounterTop", "Sofa", "Mug"}}});
  ClassWords::WordSet w;
  ClassWords::AddTextWords("Put the mug in the refrigerator, not on the countertop.", &w);
  EXPECT_TRUE(cw.Names("PutObject", 1, w));   // "refrigerator"
  EXPECT_TRUE(cw.Names("PutObject", 2, w));   // "countertop"
  EXPECT_FALSE(cw.Names("PutObject", 3, w));  // no "couch", no "sofa"
  EXPECT_TRUE(cw.Names("PutObject", 4, w));
}

}  // namespace
}  // namespace embert::policy
