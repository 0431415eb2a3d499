#include "embert/policy/options.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "embert/model/config.h"
#include "embert/policy/policy.h"

namespace embert::policy {
namespace {

using ::testing::HasSubstr;

// `text` in single quotes, as the errors quote what they refuse.
std::string Quoted(std::string_view text) {
  std::string q(1, '\'');
  q.append(text);
  q.push_back('\'');
  return q;
}

// Whether each rule of `o` runs, in table order.
std::map<std::string, bool> Enabled(const PolicyOptions& o) {
  return {{"obstacle", o.obstacle.enabled},       {"interaction_recovery", o.interaction_recovery.enabled},
          {"receptacle", o.receptacle.enabled},   {"known_failure", o.known_failure.enabled},
          {"loop_escape", o.loop_escape.enabled}, {"object_grounding", o.object_grounding.enabled},
          {"early_stop", o.early_stop.enabled},   {"instruction_stall", o.instruction_stall.enabled}};
}

// Every field of `a` and `b` but the preset's name.
void ExpectSameOptions(const PolicyOptions& a, const PolicyOptions& b) {
  EXPECT_EQ(Enabled(a), Enabled(b));
  EXPECT_EQ(OptionValues(a), OptionValues(b));  // every key of the table
}

PolicyOptions MustPreset(std::string_view name) {
  absl::StatusOr<PolicyOptions> o = Preset(name);
  EXPECT_TRUE(o.ok()) << o.status();
  return o.ok() ? *o : PolicyOptions{};
}

TEST(PresetTest, EmbertRunsTheObstacleRuleAndTheRecoveryOnly) {
  const PolicyOptions o = MustPreset("embert");
  EXPECT_EQ(o.preset, "embert");
  std::map<std::string, bool> want;
  for (const auto& [rule, on] : Enabled(o)) want[rule] = rule == "obstacle" || rule == "interaction_recovery";
  EXPECT_EQ(Enabled(o), want);
  EXPECT_EQ(o.interaction_recovery.max_other_objects, 1024);  // every object, as DESIGN §3
  EXPECT_FALSE(o.interaction_recovery.by_reason);
  EXPECT_FALSE(o.interaction_recovery.approach);
  EXPECT_TRUE(o.Validate().ok());
  // the default preset
  EXPECT_EQ(kDefaultPreset, "embert");
  ASSERT_FALSE(PresetNames().empty());
  EXPECT_EQ(PresetNames()[0], kDefaultPreset);
}

TEST(PresetTest, GuidedRunsEveryRule) {
  const PolicyOptions o = MustPreset("guided");
  EXPECT_EQ(o.preset, "guided");
  // chosen on dev: a failed interaction moves at once
  EXPECT_EQ(o.interaction_recovery.max_other_objects, 0);
  for (const auto& [rule, on] : Enabled(o)) EXPECT_TRUE(on) << rule;
  EXPECT_TRUE(o.interaction_recovery.by_reason);
  // each added SR on dev
  EXPECT_TRUE(o.interaction_recovery.approach);
  EXPECT_TRUE(o.early_stop.look_at);
  EXPECT_TRUE(o.early_stop.movable);
  EXPECT_TRUE(o.early_stop.second_object);
  EXPECT_TRUE(o.early_stop.pick);
  EXPECT_TRUE(o.early_stop.skip_source);
  EXPECT_TRUE(o.Validate().ok());
}

TEST(PresetTest, NetworkRunsNoRule) {
  const PolicyOptions o = MustPreset("network");
  EXPECT_EQ(o.preset, "network");
  for (const auto& [rule, on] : Enabled(o)) EXPECT_FALSE(on) << rule;
  EXPECT_TRUE(o.Validate().ok());
}

TEST(PresetTest, EveryNamedPresetExistsAndAnUnknownOneNamesThem) {
  EXPECT_EQ(std::vector<std::string_view>(PresetNames().begin(), PresetNames().end()),
            (std::vector<std::string_view>{"embert", "guided", "network"}));
  for (std::string_view name : PresetNames()) EXPECT_TRUE(Preset(name).ok()) << name;
  for (std::string_view bad : {"", "Embert", "guided ", "moca"}) {
    absl::StatusOr<PolicyOptions> o = Preset(bad);
    ASSERT_FALSE(o.ok()) << bad;
    EXPECT_EQ(o.status().code(), absl::StatusCode::kInvalidArgument);
    for (std::string_view name : PresetNames()) EXPECT_THAT(o.status().message(), HasSubstr(name)) << bad;
  }
  // a long name is cut in the message
  absl::StatusOr<PolicyOptions> o = Preset(std::string(1000, 'x'));
  ASSERT_FALSE(o.ok());
  EXPECT_LT(o.status().message().size(), 200u);
}

TEST(OptionKeysTest, TheTableHasEveryRuleAndOption) {
  std::vector<std::string> keys;
  for (const OptionKey& k : OptionKeys()) {
    keys.emplace_back(k.key);
    EXPECT_FALSE(k.help.empty()) << k.key;
    EXPECT_EQ(k.boolean, k.bool_field != nullptr) << k.key;
    EXPECT_EQ(!k.boolean, k.int_field != nullptr) << k.key;
    EXPECT_LE(k.lo, k.hi) << k.key;
    const std::string_view rule = k.key.substr(0, k.key.find('.'));
    EXPECT_TRUE(Enabled(PolicyOptions{}).contains(std::string(rule))) << k.key;
  }
  EXPECT_EQ(keys, (std::vector<std::string>{
                      "obstacle", "interaction_recovery", "interaction_recovery.max_other_objects",
                      "interaction_recovery.by_reason", "interaction_recovery.approach", "receptacle",
                      "known_failure", "loop_escape", "loop_escape.arrivals", "object_grounding",
                      "early_stop", "early_stop.max_stops", "early_stop.look_at", "early_stop.movable",
                      "early_stop.second_object", "early_stop.pick", "early_stop.skip_source",
                      "instruction_stall", "instruction_stall.steps"}));
}

TEST(SetOptionTest, SetsRulesBooleansAndIntegers) {
  PolicyOptions o = MustPreset("network");
  ASSERT_TRUE(SetOption(&o, "loop_escape", "on").ok());
  EXPECT_TRUE(o.loop_escape.enabled);
  ASSERT_TRUE(SetOption(&o, "loop_escape", "off").ok());
  EXPECT_FALSE(o.loop_escape.enabled);
  ASSERT_TRUE(SetOption(&o, "early_stop", "true").ok());
  EXPECT_TRUE(o.early_stop.enabled);
  ASSERT_TRUE(SetOption(&o, "early_stop", "false").ok());
  EXPECT_FALSE(o.early_stop.enabled);
  ASSERT_TRUE(SetOption(&o, "interaction_recovery.by_reason", "true").ok());
  EXPECT_TRUE(o.interaction_recovery.by_reason);
  ASSERT_TRUE(SetOption(&o, "interaction_recovery.by_reason", "off").ok());
  EXPECT_FALSE(o.interaction_recovery.by_reason);
  ASSERT_TRUE(SetOption(&o, "interaction_recovery.max_other_objects", "0").ok());
  EXPECT_EQ(o.interaction_recovery.max_other_objects, 0);
  ASSERT_TRUE(SetOption(&o, "interaction_recovery.max_other_objects", "1024").ok());
  EXPECT_EQ(o.interaction_recovery.max_other_objects, 1024);
  ASSERT_TRUE(SetOption(&o, "loop_escape.arrivals", "1").ok());
  EXPECT_EQ(o.loop_escape.arrivals, 1);
  ASSERT_TRUE(SetOption(&o, "loop_escape.arrivals", "1000").ok());
  EXPECT_EQ(o.loop_escape.arrivals, 1000);
  ASSERT_TRUE(SetOption(&o, "early_stop.max_stops", "7").ok());
  EXPECT_EQ(o.early_stop.max_stops, 7);
  ASSERT_TRUE(SetOption(&o, "instruction_stall.steps", "12").ok());
  EXPECT_EQ(o.instruction_stall.steps, 12);
  EXPECT_TRUE(o.Validate().ok());
}

TEST(SetOptionTest, AnUnknownKeyIsRefusedByName) {
  PolicyOptions o = MustPreset("embert");
  for (std::string_view key : {"obstacles", "loop_escape.arrival", "Obstacle", "", ".", "early_stop.",
                               "interaction_recovery.enabled", "preset"}) {
    absl::Status s = SetOption(&o, key, "on");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << key;
    EXPECT_THAT(s.message(), HasSubstr(Quoted(key))) << key;
  }
  ExpectSameOptions(o, MustPreset("embert"));
}

TEST(SetOptionTest, ABadValueIsRefusedNamingTheKeyAndTheLimit) {
  PolicyOptions o = MustPreset("guided");
  for (std::string_view value : {"abc", "1x", "", " 5", "5 ", "+5", "0x10", "4.0", "99999999999"}) {
    absl::Status s = SetOption(&o, "loop_escape.arrivals", value);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << "'" << value << "'";
    EXPECT_THAT(s.message(), HasSubstr("loop_escape.arrivals")) << value;
    EXPECT_THAT(s.message(), HasSubstr("[1, 1000]")) << value;
    EXPECT_THAT(s.message(), HasSubstr(Quoted(value))) << value;
  }
  for (std::string_view value : {"abc", "1", "0", "yes", "", "ON", "On"}) {
    absl::Status s = SetOption(&o, "obstacle", value);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << value;
    EXPECT_THAT(s.message(), HasSubstr("obstacle")) << value;
    EXPECT_THAT(s.message(), HasSubstr("on|off|true|false")) << value;
    s = SetOption(&o, "interaction_recovery.by_reason", value);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << value;
    EXPECT_THAT(s.message(), HasSubstr("interaction_recovery.by_reason")) << value;
  }
  ExpectSameOptions(o, MustPreset("guided"));  // nothing was set
}

TEST(SetOptionTest, AValueOutOfRangeIsRefusedNamingTheKeyAndTheLimit) {
  struct Case {
    const char* key;
    const char* value;
    const char* limit;
  };
  PolicyOptions o = MustPreset("guided");
  for (const Case& c :
       {Case{"loop_escape.arrivals", "0", "[1, 1000]"}, Case{"loop_escape.arrivals", "1001", "[1, 1000]"},
        Case{"loop_escape.arrivals", "-4", "[1, 1000]"},
        Case{"interaction_recovery.max_other_objects", "-1", "[0, 1024]"},
        Case{"interaction_recovery.max_other_objects", "1025", "[0, 1024]"},
        Case{"early_stop.max_stops", "0", "[1, 1000]"}, Case{"early_stop.max_stops", "1001", "[1, 1000]"},
        Case{"instruction_stall.steps", "0", "[1, 1000]"},
        Case{"instruction_stall.steps", "1001", "[1, 1000]"}}) {
    absl::Status s = SetOption(&o, c.key, c.value);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.key << " = " << c.value;
    EXPECT_THAT(s.message(), HasSubstr(c.key));
    EXPECT_THAT(s.message(), HasSubstr(c.value));
    EXPECT_THAT(s.message(), HasSubstr(c.limit));
  }
  ExpectSameOptions(o, MustPreset("guided"));
}

TEST(ValidateTest, AFieldOutOfRangeIsRefusedAndNoPolicyIsMade) {
  model::ModelConfig config;
  config.actions = model::ModelConfig::AlfredActions();
  config.hidden_size = 8;
  config.objects_per_view = {4, 2, 2, 2};
  PolicyOptions o = MustPreset("network");
  o.loop_escape.arrivals = 0;  // checked even with the rule off
  absl::Status s = o.Validate();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("loop_escape.arrivals = 0"));
  EXPECT_THAT(s.message(), HasSubstr("[1, 1000]"));
  absl::StatusOr<std::unique_ptr<StepPolicy>> p = StepPolicy::Create(config, o);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(p.status().message(), HasSubstr("loop_escape.arrivals"));

  o = MustPreset("network");
  o.interaction_recovery.max_other_objects = 1025;
  EXPECT_THAT(o.Validate().message(), HasSubstr("interaction_recovery.max_other_objects = 1025"));
  o = MustPreset("network");
  o.early_stop.max_stops = 0;
  EXPECT_THAT(o.Validate().message(), HasSubstr("early_stop.max_stops = 0"));
  o = MustPreset("network");
  o.instruction_stall.steps = 1001;
  EXPECT_THAT(o.Validate().message(), HasSubstr("instruction_stall.steps = 1001"));
  for (std::string_view name : PresetNames()) {
    EXPECT_TRUE(StepPolicy::Create(config, MustPreset(name)).ok()) << name;
  }
}

TEST(OptionValuesTest, ListsEveryKeyInTableOrderAsSetOptionReadsIt) {
  const std::vector<std::pair<std::string, std::string>> v = OptionValues(MustPreset("embert"));
  ASSERT_EQ(v.size(), OptionKeys().size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i].first, OptionKeys()[i].key);
  const std::map<std::string, std::string> m(v.begin(), v.end());
  EXPECT_EQ(m.at("obstacle"), "on");
  EXPECT_EQ(m.at("interaction_recovery"), "on");
  EXPECT_EQ(m.at("interaction_recovery.max_other_objects"), "1024");
  EXPECT_EQ(m.at("interaction_recovery.by_reason"), "false");
  EXPECT_EQ(m.at("receptacle"), "off");
  EXPECT_EQ(m.at("loop_escape.arrivals"), "4");
  EXPECT_EQ(m.at("early_stop.max_stops"), "30");
  EXPECT_EQ(m.at("instruction_stall.steps"), "40");
}

TEST(OptionValuesTest, SettingEachValueBackGivesTheSameOptions) {
  PolicyOptions odd = MustPreset("network");
  odd.receptacle.enabled = true;
  odd.early_stop.enabled = true;
  odd.interaction_recovery.max_other_objects = 1024;
  odd.interaction_recovery.by_reason = true;
  odd.loop_escape.arrivals = 1;
  odd.early_stop.max_stops = 1000;
  odd.instruction_stall.steps = 17;
  std::vector<PolicyOptions> all = {odd};
  for (std::string_view name : PresetNames()) all.push_back(MustPreset(name));
  for (const PolicyOptions& want : all) {
    // start from options unlike `want` in every field
    PolicyOptions got = want;
    got.obstacle.enabled = !got.obstacle.enabled;
    got.interaction_recovery.enabled = !got.interaction_recovery.enabled;
    got.interaction_recovery.by_reason = !got.interaction_recovery.by_reason;
    got.receptacle.enabled = !got.receptacle.enabled;
    got.known_failure.enabled = !got.known_failure.enabled;
    got.loop_escape.enabled = !got.loop_escape.enabled;
    got.object_grounding.enabled = !got.object_grounding.enabled;
    got.early_stop.enabled = !got.early_stop.enabled;
    got.instruction_stall.enabled = !got.instruction_stall.enabled;
    got.interaction_recovery.max_other_objects = want.interaction_recovery.max_other_objects == 3 ? 4 : 3;
    got.loop_escape.arrivals = want.loop_escape.arrivals == 3 ? 4 : 3;
    got.early_stop.max_stops = want.early_stop.max_stops == 3 ? 4 : 3;
    got.instruction_stall.steps = want.instruction_stall.steps == 3 ? 4 : 3;
    for (const auto& [key, value] : OptionValues(want)) {
      ASSERT_TRUE(SetOption(&got, key, value).ok()) << key << " = " << value;
    }
    SCOPED_TRACE(want.preset);
    ExpectSameOptions(got, want);
    EXPECT_EQ(OptionValues(got), OptionValues(want));
  }
}

TEST(ResolveOptionsTest, AppliesOverridesToThePreset) {
  absl::StatusOr<PolicyOptions> o =
      ResolveOptions("network", {{"loop_escape", "on"}, {"loop_escape.arrivals", "9"}});
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->preset, "network");
  EXPECT_TRUE(o->loop_escape.enabled);
  EXPECT_EQ(o->loop_escape.arrivals, 9);
  EXPECT_FALSE(o->obstacle.enabled);
  PolicyOptions want = MustPreset("network");
  want.loop_escape.enabled = true;
  want.loop_escape.arrivals = 9;
  ExpectSameOptions(*o, want);

  // empty: the default preset, overrides included
  o = ResolveOptions("", {{"obstacle", "off"}});
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->preset, "embert");
  EXPECT_FALSE(o->obstacle.enabled);
  EXPECT_TRUE(o->interaction_recovery.enabled);
  o = ResolveOptions("", {});
  ASSERT_TRUE(o.ok()) << o.status();
  ExpectSameOptions(*o, MustPreset("embert"));
  o = ResolveOptions("guided", {{"instruction_stall", "off"}, {"early_stop.max_stops", "2"}});
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_FALSE(o->instruction_stall.enabled);
  EXPECT_EQ(o->early_stop.max_stops, 2);
  EXPECT_TRUE(o->known_failure.enabled);
}

TEST(ResolveOptionsTest, RefusesAnUnknownPresetOrABadOverride) {
  absl::StatusOr<PolicyOptions> o = ResolveOptions("moca", {});
  ASSERT_FALSE(o.ok());
  EXPECT_EQ(o.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(o.status().message(), HasSubstr("embert, guided, network"));
  o = ResolveOptions("guided", {{"obstacle", "on"}, {"loop_escape.arrivals", "0"}});
  ASSERT_FALSE(o.ok());
  EXPECT_EQ(o.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(o.status().message(), HasSubstr("loop_escape.arrivals"));
  EXPECT_THAT(o.status().message(), HasSubstr("[1, 1000]"));
  o = ResolveOptions("embert", {{"no_such_rule", "on"}});
  ASSERT_FALSE(o.ok());
  EXPECT_THAT(o.status().message(), HasSubstr("no_such_rule"));
}

}  // namespace
}  // namespace embert::policy
