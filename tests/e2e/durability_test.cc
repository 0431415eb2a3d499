// Durability end to end: an evaluation through embertd and embert-sim that are
// killed (SIGKILL) and restarted on their state_dirs while it runs finishes
// with every episode's outcome equal to an uninterrupted run's.
#include <signal.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "daemon.h"
#include "nlohmann/json.hpp"

namespace embert::e2e {
namespace {

std::vector<std::string> Embertd(const std::string& sock, const std::string& state) {
  std::vector<std::string> argv = {Binary("embertd"), "--model", EMBERT_SOURCE_DIR "/models/embert-small",
                                   "--threads",       "1",       "--listen",
                                   "unix:" + sock};
  if (!state.empty()) argv.insert(argv.end(), {"--state-dir", state});
  return argv;
}

std::vector<std::string> Sim(const std::string& sock, const std::string& state) {
  std::vector<std::string> argv = {Binary("embert-sim"), "serve",      "--listen", "unix:" + sock,
                                   "--render-threads",   "2",          "--alfred", EMBERT_ALFRED_DIR,
                                   "--platform",         "surfaceless"};
  if (!state.empty()) argv.insert(argv.end(), {"--state-dir", state});
  return argv;
}

std::vector<std::string> Eval(const std::string& dir, const std::string& json) {
  return {Binary("embert"), "eval",
          "--split",        "valid_seen",
          "--limit",        "6",
          "--stride",       "37",
          "--annotations",  "first",
          "--max-steps",    "60",
          "--jobs",         "2",
          "--server",       "unix:" + dir + "/agent.sock",
          "--sim",          "unix:" + dir + "/sim.sock",
          "--json",         json};
}

// What an episode came to, without its timings.
std::vector<nlohmann::json> Outcomes(const std::string& path) {
  nlohmann::json j = nlohmann::json::parse(ReadFile(path), nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << path;
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& e : j["episodes_detail"]) out.push_back(e);
  return out;
}

TEST(Durability, AnEvaluationRidesThroughKillsOfBothDaemons) {
  const std::string plain = FreshDir("plain"), durable = FreshDir("durable");
  {
    auto agent = Daemon::Start(Embertd(plain + "/agent.sock", ""));
    ASSERT_TRUE(agent.ok()) << agent.status();
    auto sim = Daemon::Start(Sim(plain + "/sim.sock", ""));
    ASSERT_TRUE(sim.ok()) << sim.status();
    CommandResult r = RunCommand(Eval(plain, plain + "/eval.json"), absl::Seconds(300));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::string agent_state = durable + "/agent-state", sim_state = durable + "/sim-state";
  auto agent = Daemon::Start(Embertd(durable + "/agent.sock", agent_state));
  ASSERT_TRUE(agent.ok()) << agent.status();
  auto sim = Daemon::Start(Sim(durable + "/sim.sock", sim_state));
  ASSERT_TRUE(sim.ok()) << sim.status();
  Background eval(Eval(durable, durable + "/eval.json"));
  // kill -9 each daemon in turn while episodes are open, and start it again on its state
  std::string restored;
  for (int round = 0; round < 4; ++round) {
    absl::SleepFor(absl::Milliseconds(1500 + 300 * round));
    if (round % 2 == 0) {
      agent->Stop(SIGKILL);
      auto again = Daemon::Start(Embertd(durable + "/agent.sock", agent_state));
      ASSERT_TRUE(again.ok()) << again.status();
      agent = std::move(again);
    } else {
      sim->Stop(SIGKILL);
      auto again = Daemon::Start(Sim(durable + "/sim.sock", sim_state));
      ASSERT_TRUE(again.ok()) << again.status();
      sim = std::move(again);
    }
    restored += (round % 2 == 0 ? agent : sim)->Log();
  }
  CommandResult r = eval.Wait(absl::Seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // at least one restart found open sessions or episodes to continue
  EXPECT_TRUE(restored.find("event=session_restored") != std::string::npos ||
              restored.find("event=episode_restored") != std::string::npos)
      << restored;
  const std::vector<nlohmann::json> expected = Outcomes(plain + "/eval.json"),
                                    got = Outcomes(durable + "/eval.json");
  ASSERT_EQ(got.size(), expected.size());
  ASSERT_EQ(got.size(), 6u);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].dump(), expected[i].dump()) << "episode " << i;
  std::filesystem::remove_all(plain);
  std::filesystem::remove_all(durable);
}

}  // namespace
}  // namespace embert::e2e
