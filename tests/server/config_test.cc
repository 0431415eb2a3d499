#include "embert/server/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "embert/client/channel.h"
#include "embert/server/flags.h"
#include "nlohmann/json.hpp"

namespace embert::server {
namespace {

ServerConfig WithModel() {
  ServerConfig c;
  c.model_dir = "/models/tiny";
  return c;
}

TEST(ServerConfigTest, DefaultsWithAModelDirAreValid) {
  EXPECT_TRUE(WithModel().Validate().ok());
  ServerConfig c;
  absl::Status s = c.Validate();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("model_dir"), absl::string_view::npos);
}

TEST(ServerConfigTest, JsonSetsEveryKeyAndRoundTrips) {
  auto c = ParseServerConfigJson(R"({"listen": ["unix:/tmp/a.sock", "0.0.0.0:1234"],
      "model_dir": "m", "threads": 2, "max_batch": 4, "max_queue_delay_us": 500,
      "batch_workers": 2, "max_sessions": 10, "max_session_bytes": 1073741824,
      "idle_timeout_s": 30, "max_message_bytes": 100000, "max_goal_chars": 10,
      "max_instructions": 3, "max_instruction_chars": 20, "shutdown_grace_s": 5,
      "policy": "guided", "policy_options": ["loop_escape.arrivals=6", "early_stop=off"],
      "policies": ["guided", "embert"], "policy_overrides": false, "log_level": "debug"})");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->listen.size(), 2u);
  EXPECT_EQ(c->listen[0], "unix:/tmp/a.sock");
  EXPECT_EQ(c->max_batch, 4);
  EXPECT_EQ(c->max_session_bytes, int64_t{1} << 30);
  EXPECT_EQ(c->log_level, "debug");
  EXPECT_EQ(c->policy, "guided");
  EXPECT_EQ(c->PolicyOptionMap(),
            (std::map<std::string, std::string>{{"loop_escape.arrivals", "6"}, {"early_stop", "off"}}));
  EXPECT_EQ(c->policies, (std::vector<std::string>{"guided", "embert"}));
  EXPECT_FALSE(c->policy_overrides);
  EXPECT_TRUE(c->Validate().ok());
  auto back = ParseServerConfigJson(ServerConfigToJson(*c));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(ServerConfigToJson(*back), ServerConfigToJson(*c));
}

TEST(ServerConfigTest, RefusesUnknownKeysWrongTypesAndRanges) {
  auto unknown = ParseServerConfigJson(R"({"max_btach": 4})");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("max_btach"), absl::string_view::npos);

  auto type = ParseServerConfigJson(R"({"max_batch": "4"})");
  ASSERT_FALSE(type.ok());
  EXPECT_NE(type.status().message().find("max_batch must be an integer"), absl::string_view::npos);

  auto flag = ParseServerConfigJson(R"({"policy_overrides": 1})");
  ASSERT_FALSE(flag.ok());
  EXPECT_NE(flag.status().message().find("policy_overrides must be true or false, got 1"),
            absl::string_view::npos)
      << flag.status();

  auto listen = ParseServerConfigJson(R"({"listen": "127.0.0.1:1"})");
  EXPECT_FALSE(listen.ok());
  EXPECT_FALSE(ParseServerConfigJson("[1, 2]").ok());
  EXPECT_FALSE(ParseServerConfigJson("{not json").ok());

  ServerConfig c = WithModel();
  c.max_batch = 0;
  absl::Status s = c.Validate();
  EXPECT_NE(s.message().find("max_batch = 0 is outside [1, 256]"), absl::string_view::npos) << s;
  c = WithModel();
  c.policy = "clever";
  EXPECT_NE(
      c.Validate().message().find("config: policy: policy 'clever' is not one of embert, guided, network"),
      absl::string_view::npos)
      << c.Validate();
  c = WithModel();
  c.policy_options = {"loop_escape.arrivals=1001"};
  EXPECT_NE(c.Validate().message().find("loop_escape.arrivals = 1001 is outside [1, 1000]"),
            absl::string_view::npos)
      << c.Validate();
  c = WithModel();
  c.policy_options = {"loop_escape"};
  EXPECT_NE(c.Validate().message().find("'loop_escape' is not KEY=VALUE"), absl::string_view::npos)
      << c.Validate();
  c = WithModel();
  c.policies = {"guided"};
  EXPECT_NE(c.Validate().message().find("policy 'embert' is not among policies (guided)"),
            absl::string_view::npos)
      << c.Validate();
  c = WithModel();
  c.listen = {"localhost"};
  EXPECT_NE(c.Validate().message().find("'localhost'"), absl::string_view::npos);
  c = WithModel();
  c.log_level = "loud";
  EXPECT_FALSE(c.Validate().ok());
  c = WithModel();
  c.weights = "int4";
  EXPECT_NE(c.Validate().message().find("config: weights 'int4' is neither fp32 nor int8"),
            absl::string_view::npos)
      << c.Validate();
  c.weights = "int8";
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
  c = WithModel();
  c.max_session_bytes = 10;
  EXPECT_NE(c.Validate().message().find("max_session_bytes"), absl::string_view::npos);
  c = WithModel();
  c.metrics_listen = "9464";
  EXPECT_NE(c.Validate().message().find("config: metrics_listen = \"9464\" is not HOST:PORT"),
            absl::string_view::npos)
      << c.Validate();
  c.metrics_listen = "127.0.0.1:0";
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
  c.metrics_listen = "";  // off
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
}

// The key table is the one list of the settings: the dump has every key,
// every integer key's range is what Validate() enforces, and every key is a flag.
TEST(ServerConfigTest, OneTableDrivesTheJsonTheRangesAndTheFlags) {
  const nlohmann::json dumped = nlohmann::json::parse(ServerConfigToJson(WithModel()));
  EXPECT_EQ(dumped.size(), ServerConfigKeys().size());
  CLI::App app;
  ServerFlags flags;
  AddServerFlags(app, &flags);
  for (const ServerConfigKey& k : ServerConfigKeys()) {
    EXPECT_TRUE(dumped.contains(k.name)) << k.name;
    std::string flag = std::string("--") + k.name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    EXPECT_NE(app.get_option_no_throw(flag), nullptr) << flag;
    if (!dumped[k.name].is_number_integer()) continue;
    for (const int64_t bad : {k.lo - 1, k.hi + 1}) {
      nlohmann::json j = dumped;
      j[k.name] = bad;
      absl::StatusOr<ServerConfig> c = ParseServerConfigJson(j.dump());
      const absl::Status s = c.ok() ? c->Validate() : c.status();
      EXPECT_NE(s.message().find(std::string(k.name) + " = " + std::to_string(bad) + " is outside"),
                absl::string_view::npos)
          << s;
    }
  }
}

// `embertd &` then `embert run` with no address flags reach each other;
// EMBERT_SERVER moves the client.
TEST(ServerConfigTest, TheClientsDefaultAddressIsEmbertdsDefault) {
  ASSERT_EQ(ServerConfig().listen.size(), 1u);
  EXPECT_EQ(ServerConfig().listen[0], client::kDefaultServerAddress);
  const char* saved = std::getenv("EMBERT_SERVER");
  const std::string restore = saved != nullptr ? saved : "";
  unsetenv("EMBERT_SERVER");
  EXPECT_EQ(client::DefaultServerAddress(), ServerConfig().listen[0]);
  setenv("EMBERT_SERVER", "unix:/tmp/elsewhere.sock", 1);
  EXPECT_EQ(client::DefaultServerAddress(), "unix:/tmp/elsewhere.sock");
  if (saved != nullptr) {
    setenv("EMBERT_SERVER", restore.c_str(), 1);
  } else {
    unsetenv("EMBERT_SERVER");
  }
}

absl::StatusOr<ServerConfig> ParseArgs(std::vector<std::string> args) {
  CLI::App app;
  ServerFlags flags;
  AddServerFlags(app, &flags);
  std::vector<const char*> argv = {"embertd"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), const_cast<char**>(argv.data()));
  return ResolveServerConfig(flags);
}

TEST(ServerFlagsTest, FlagsOverrideTheFileWhichOverridesDefaults) {
  std::string path = ::testing::TempDir() + "/embertd_config_test.json";
  {
    std::ofstream out(path);
    out << R"({"model_dir": "from-file", "max_batch": 3, "idle_timeout_s": 77})";
  }
  auto c = ParseArgs({"--config", path, "--max-batch", "5", "--listen", "unix:/tmp/x.sock",
                      "--listen", "127.0.0.1:0"});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->model_dir, "from-file");
  EXPECT_EQ(c->max_batch, 5);
  EXPECT_EQ(c->idle_timeout_s, 77);
  EXPECT_EQ(c->max_queue_delay_us, ServerConfig().max_queue_delay_us);
  ASSERT_EQ(c->listen.size(), 2u);
  EXPECT_EQ(c->listen[1], "127.0.0.1:0");

  EXPECT_EQ(c->policy, "embert");  // EmBERT by default
  auto guided = ParseArgs({"--config", path, "--policy", "guided", "--policy-option", "loop_escape=off",
                           "--policy-option", "instruction_stall.steps=20"});
  ASSERT_TRUE(guided.ok()) << guided.status();
  EXPECT_EQ(guided->policy, "guided");
  EXPECT_EQ(guided->policy_options,
            (std::vector<std::string>{"loop_escape=off", "instruction_stall.steps=20"}));
  auto bad = ParseArgs({"--config", path, "--policy-option", "loop_escape.arrivals=x"});
  EXPECT_NE(bad.status().message().find("loop_escape.arrivals = 'x' is not an integer"),
            absl::string_view::npos)
      << bad.status();

  auto missing = ParseArgs({"--config", path + ".absent"});
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  auto invalid = ParseArgs({"--model-dir", "m", "--max-batch", "1000"});
  EXPECT_NE(invalid.status().message().find("max_batch"), absl::string_view::npos);
}

TEST(ServerFlagsTest, NoModelFlagFallsBackToEnvThenTheShippedModel) {
  const char* saved = std::getenv("EMBERT_MODEL_DIR");
  const std::string restore = saved != nullptr ? saved : "";

  setenv("EMBERT_MODEL_DIR", "/srv/models/mine", 1);
  auto from_env = ParseArgs({});
  ASSERT_TRUE(from_env.ok()) << from_env.status();
  EXPECT_EQ(from_env->model_dir, "/srv/models/mine");
  auto flag_wins = ParseArgs({"--model", "given"});
  ASSERT_TRUE(flag_wins.ok()) << flag_wins.status();
  EXPECT_EQ(flag_wins->model_dir, "given");

  // without the variable: the shipped folder next to the executable, when there is one
  unsetenv("EMBERT_MODEL_DIR");
  const std::string shipped = DefaultModelDir();
  if (!shipped.empty()) {
    EXPECT_TRUE(std::ifstream(shipped + "/config.json").good()) << shipped;
    EXPECT_NE(shipped.find(kDefaultModelName), std::string::npos) << shipped;
    auto c = ParseArgs({});
    ASSERT_TRUE(c.ok()) << c.status();
    EXPECT_EQ(c->model_dir, shipped);
  } else {
    auto c = ParseArgs({});
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.status().message().find("model_dir"), absl::string_view::npos);
  }
  if (saved != nullptr) setenv("EMBERT_MODEL_DIR", restore.c_str(), 1);
}

}  // namespace
}  // namespace embert::server
