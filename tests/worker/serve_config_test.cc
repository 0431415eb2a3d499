#include "service/serve_config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "embert/client/channel.h"
#include "nlohmann/json.hpp"
#include "rpc/command_line.h"

namespace embert::sim_worker {
namespace {

absl::Status ParseAndValidate(const std::string& text) {
  absl::StatusOr<ServeConfig> c = ParseServeConfigJson(text);
  return c.ok() ? c->Validate() : c.status();
}

TEST(ServeConfigTest, JsonSetsEveryKeyAndRoundTrips) {
  auto c = ParseServeConfigJson(R"({"listen": ["unix:/run/embert/embert-sim.sock", "127.0.0.1:50061"],
      "render_threads": 2, "max_episodes": 10, "idle_timeout_s": 30, "alfred": "/srv/alfred",
      "platform": "surfaceless", "asset_dir": "/usr/share/embert/assets", "log_level": "warn",
      "shutdown_grace_s": 5, "state_dir": "/var/lib/embert/embert-sim", "durability": "interval",
      "tenant_max_episodes": 4, "metrics_listen": "127.0.0.1:9465"})");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->listen, (std::vector<std::string>{"unix:/run/embert/embert-sim.sock", "127.0.0.1:50061"}));
  EXPECT_EQ(c->render_threads, 2);
  EXPECT_EQ(c->alfred, "/srv/alfred");
  EXPECT_EQ(c->durability, "interval");
  ASSERT_TRUE(c->Validate().ok()) << c->Validate();
  absl::StatusOr<SimServerConfig> server = c->ToServerConfig();
  ASSERT_TRUE(server.ok()) << server.status();
  EXPECT_EQ(server->service.max_episodes, 10);
  EXPECT_EQ(server->service.state_dir, "/var/lib/embert/embert-sim");
  EXPECT_EQ(server->renderer.asset_dir, "/usr/share/embert/assets");
  EXPECT_EQ(server->renderer.platform, sim::render::EglPlatform::kSurfaceless);
  EXPECT_EQ(server->metrics_listen, "127.0.0.1:9465");
  auto back = ParseServeConfigJson(ServeConfigToJson(*c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ServeConfigToJson(*back), ServeConfigToJson(*c));
}

TEST(ServeConfigTest, RefusesUnknownKeysWrongTypesAndBadValuesNamingThem) {
  struct Case {
    const char* json;
    const char* message;
  };
  for (const Case& t : std::vector<Case>{
           {R"({"render_thread": 2})", "config: unknown key 'render_thread'"},
           {R"({"render_threads": "2"})", "config: render_threads must be an integer, got \"2\""},
           {R"({"listen": "127.0.0.1:1"})", "config: listen must be an array of strings"},
           {R"({"render_threads": 65})", "config: render_threads = 65 is outside [1, 64]"},
           {R"({"max_episodes": 0})", "config: max_episodes = 0 is outside [1, 100000]"},
           {R"({"idle_timeout_s": 5000000000})", "config: idle_timeout_s = 5000000000 is outside [1, 86400]"},
           {R"({"shutdown_grace_s": -1})", "config: shutdown_grace_s = -1 is outside [0, 3600]"},
           {R"({"log_level": "loud"})", "config: log_level 'loud' is not one of trace"},
           {R"({"platform": "x11"})", "config: platform: egl platform 'x11'"},
           {R"({"durability": "never"})", "config: durability = \"never\" is neither step nor interval"},
           {R"({"listen": ["nowhere"]})", "config: listen = \"nowhere\" is neither host:port"},
           {R"({"metrics_listen": "9465"})", "config: metrics_listen"},
           {R"([1])", "config: top level must be an object"},
       }) {
    const absl::Status s = ParseAndValidate(t.json);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << t.json;
    EXPECT_NE(s.message().find(t.message), absl::string_view::npos) << t.json << " -> " << s;
  }
}

// Every key is a flag of the same name, and every integer key's range is enforced.
TEST(ServeConfigTest, OneTableDrivesTheJsonTheRangesAndTheFlags) {
  const nlohmann::json dumped = nlohmann::json::parse(ServeConfigToJson(ServeConfig()));
  EXPECT_EQ(dumped.size(), ServeConfigKeys().size());
  CLI::App app;
  ServeFlags flags;
  AddServeFlags(app, &flags);
  for (const ServeConfigKey& k : ServeConfigKeys()) {
    std::string flag = std::string("--") + k.name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    EXPECT_NE(app.get_option_no_throw(flag), nullptr) << flag;
    if (!dumped[k.name].is_number_integer()) continue;
    for (const int64_t bad : {k.lo - 1, k.hi + 1}) {
      nlohmann::json j = dumped;
      j[k.name] = bad;
      EXPECT_NE(ParseAndValidate(j.dump()).message().find(std::string(k.name) + " = " + std::to_string(bad)),
                absl::string_view::npos)
          << k.name;
    }
  }
  EXPECT_EQ(ServeConfig().listen[0], client::kDefaultSimAddress);
}

absl::StatusOr<ServeConfig> ParseArgs(const std::vector<std::string>& args) {
  CLI::App app;
  ServeFlags flags;
  AddServeFlags(app, &flags);
  testing::ParseCommandLine(app, "serve", args);
  return ResolveServeConfig(flags);
}

TEST(ServeFlagsTest, FlagsOverrideTheFileWhichOverridesDefaults) {
  const std::string path = ::testing::TempDir() + "/embert_sim_serve_config_test.json";
  {
    std::ofstream out(path);
    out << R"({"render_threads": 3, "max_episodes": 7, "alfred": "/from/file"})";
  }
  auto c = ParseArgs({"--config", path, "--max-episodes", "9", "--listen", "unix:/tmp/s.sock"});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->render_threads, 3);
  EXPECT_EQ(c->max_episodes, 9);
  EXPECT_EQ(c->alfred, "/from/file");
  EXPECT_EQ(c->listen, (std::vector<std::string>{"unix:/tmp/s.sock"}));
  EXPECT_EQ(c->idle_timeout_s, ServeConfig().idle_timeout_s);

  // a flag out of range is refused as the file's value would be
  auto bad = ParseArgs({"--config", path, "--render-threads", "0"});
  EXPECT_NE(bad.status().message().find("render_threads = 0 is outside [1, 64]"), absl::string_view::npos)
      << bad.status();
  auto missing = ParseArgs({"--config", path + ".absent"});
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  std::ofstream(path) << R"({"max_episodes": 7, "colour": "red"})";
  auto unknown = ParseArgs({"--config", path});
  EXPECT_NE(unknown.status().message().find(path + ": config: unknown key 'colour'"), absl::string_view::npos)
      << unknown.status();
}

// the EGL platform flag is --egl in every subcommand; serve also takes its key's own --platform
TEST(ServeFlagsTest, ThePlatformIsEglAsInTheOtherSubcommands) {
  EXPECT_EQ(ParseArgs({"--egl", "surfaceless"})->platform, "surfaceless");
  EXPECT_EQ(ParseArgs({"--platform", "device"})->platform, "device");
  EXPECT_NE(ParseArgs({"--egl", "x11"}).status().message().find("platform"), absl::string_view::npos);
}

TEST(ServeFlagsTest, NoAlfredFallsBackToTheEnvironmentThenDataAlfred) {
  const char* saved = std::getenv("EMBERT_ALFRED_DIR");
  const std::string restore = saved != nullptr ? saved : "";
  setenv("EMBERT_ALFRED_DIR", "/srv/alfred", 1);
  EXPECT_EQ(ParseArgs({})->alfred, "/srv/alfred");
  EXPECT_EQ(ParseArgs({"--alfred", "given"})->alfred, "given");
  unsetenv("EMBERT_ALFRED_DIR");
  EXPECT_EQ(ParseArgs({})->alfred, "data/alfred");
  if (saved != nullptr) setenv("EMBERT_ALFRED_DIR", restore.c_str(), 1);
}

// The packaged config (deploy/embert-sim.json) is one this parser takes.
TEST(ServeConfigTest, TheShippedConfigIsValid) {
  std::ifstream in(std::string(EMBERT_SOURCE_DIR) + "/deploy/embert-sim.json");
  ASSERT_TRUE(in.good());
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(ParseAndValidate(text).ok()) << ParseAndValidate(text);
}

}  // namespace
}  // namespace embert::sim_worker
