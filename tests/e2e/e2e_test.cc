// End to end: embertd and embert-sim as real processes on Unix sockets, driven
// by the embert client binary (issue 7 checks).
#include <signal.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../render/alfred_checks.h"
#include "absl/strings/str_cat.h"
#include "daemon.h"
#include "embert/sim/alfred.h"
#include "embert/sim/render/renderer.h"
#include "json_schema.h"
#include "nlohmann/json.hpp"
#include "opencv2/videoio.hpp"

namespace embert::e2e {
namespace {

constexpr const char* kLookAt =
    "valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/trial_T20190909_044715_250790";

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(FreshDir("suite"));
    const std::string model = *dir_ + "/model";
    const std::string cmd = absl::StrCat("/usr/bin/python3 ", EMBERT_SOURCE_DIR, "/tests/e2e/make_model.py ",
                                         model, " --size small --seed 0 > ", model, ".log 2>&1");
    ASSERT_EQ(std::system(cmd.c_str()), 0) << ReadFile(model + ".log");
    agent_sock_ = new std::string("unix:" + *dir_ + "/embertd.sock");
    sim_sock_ = new std::string("unix:" + *dir_ + "/sim.sock");
    auto agent =
        Daemon::Start({Binary("embertd"), "--model", model, "--listen", *agent_sock_, "--threads", "1"});
    ASSERT_TRUE(agent.ok()) << agent.status();
    agent_ = new Daemon(std::move(*agent));
    auto sim = StartSim(*sim_sock_);
    ASSERT_TRUE(sim.ok()) << sim.status();
    sim_ = new Daemon(std::move(*sim));
  }
  static void TearDownTestSuite() {
    delete sim_;
    delete agent_;
    std::filesystem::remove_all(*dir_);
  }
  static absl::StatusOr<Daemon> StartSim(const std::string& sock) {
    return Daemon::Start({Binary("embert-sim"), "serve", "--listen", sock, "--render-threads", "2",
                          "--alfred", EMBERT_ALFRED_DIR, "--platform", "surfaceless"});
  }
  static std::vector<std::string> Client(std::vector<std::string> args) {
    args.insert(args.begin(), Binary("embert"));
    return args;
  }

  static std::string* dir_;
  static std::string* agent_sock_;
  static std::string* sim_sock_;
  static Daemon* agent_;
  static Daemon* sim_;
};
std::string* EndToEnd::dir_ = nullptr;
std::string* EndToEnd::agent_sock_ = nullptr;
std::string* EndToEnd::sim_sock_ = nullptr;
Daemon* EndToEnd::agent_ = nullptr;
Daemon* EndToEnd::sim_ = nullptr;

// the expert through the service loop succeeds exactly where the in-process
// replay through rendered masks does
TEST_F(EndToEnd, ExpertEvalMatchesReplayThroughMasks) {
  const std::string json = *dir_ + "/eval_expert.json";
  CommandResult r = RunCommand(
      Client({"eval", "--split", "valid_seen", "--agent", "expert", "--limit", "20", "--stride", "12",
              "--jobs", "2", "--annotations", "first", "--sim", *sim_sock_, "--json", json}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("overall"), std::string::npos) << r.out;
  nlohmann::json j = nlohmann::json::parse(ReadFile(json));
  EXPECT_EQ(ValidateEvalJson(j), "") << j.dump(2);
  ASSERT_EQ(j["episodes"], 20);
  EXPECT_GE(j["by_task_type"].size(), 6u);  // the stride samples across types

  auto source = sim::AlfredSource::Create(EMBERT_ALFRED_DIR, "valid_seen");
  ASSERT_TRUE(source.ok()) << source.status();
  std::map<std::string, int> index;
  for (int i = 0; i < (*source)->size(); ++i) {
    auto ep = (*source)->Load(i);
    if (ep.ok()) index["valid_seen/" + ep->name] = i;
  }
  sim::render::RendererOptions options;
  options.platform = sim::render::EglPlatform::kSurfaceless;
  auto renderer = sim::render::Renderer::Create(options);
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  int same = 0, successes = 0;
  for (const auto& e : j["episodes_detail"]) {
    const std::string task = e["task"];
    ASSERT_TRUE(index.count(task)) << task;
    auto ep = (*source)->Load(index[task]);
    ASSERT_TRUE(ep.ok());
    render_checks::AgreementCounts agreement;
    render_checks::MaskReplayCounts replay;
    render_checks::CheckEpisode(*ep, **renderer, &agreement, &replay);
    const bool replay_success = replay.success == 1;
    EXPECT_EQ(e["success"].get<bool>(), replay_success) << task;
    same += e["success"].get<bool>() == replay_success;
    successes += replay_success;
  }
  EXPECT_EQ(same, 20);
  // the comparison is not vacuous: most of the sample succeeds through masks
  EXPECT_GE(successes, 10);
}

// ALFRED's protocol: by default every (trajectory, annotation) pair, under
// the server's default policy (embert), or the one asked for
TEST_F(EndToEnd, ModelEvalRunsEveryAnnotationUnderThePolicyAskedFor) {
  for (const std::string policy : {"", "guided"}) {
    // the default run writes a file; the guided one writes the JSON to stdout (--json -)
    const std::string json = policy.empty() ? *dir_ + "/eval_model.json" : "-";
    std::vector<std::string> args = {"eval",       "--split", "valid_seen", "--limit",     "2", "--stride",
                                     "97",         "--jobs",  "2",          "--max-steps", "6", "--server",
                                     *agent_sock_, "--sim",   *sim_sock_,   "--json",      json};
    if (!policy.empty()) args.insert(args.end(), {"--policy", policy});
    CommandResult r = RunCommand(Client(args));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    nlohmann::json j = nlohmann::json::parse(json == "-" ? r.out : ReadFile(json));
    if (json == "-") {
      EXPECT_NE(r.err.find("overall"), std::string::npos) << "the table goes to stderr";
    }
    EXPECT_EQ(ValidateEvalJson(j), "") << j.dump(2);
    EXPECT_EQ(j["policy"], policy.empty() ? "embert" : policy);
    EXPECT_EQ(j["annotations"], "all");
    EXPECT_EQ(j["tasks"], 2);
    std::map<std::string, std::set<int>> annotations;  // task -> the annotations it ran with
    for (const auto& e : j["episodes_detail"]) annotations[e["task"]].insert(e["annotation"].get<int>());
    ASSERT_EQ(annotations.size(), 2u);
    int episodes = 0;
    for (const auto& [task, seen] : annotations) {
      EXPECT_GE(seen.size(), 2u) << task << ": ALFRED's valid_seen tasks have several annotations";
      EXPECT_EQ(*seen.rbegin(), static_cast<int>(seen.size()) - 1) << task;  // 0..n-1, each once
      episodes += static_cast<int>(seen.size());
    }
    EXPECT_EQ(j["episodes"], episodes);
    for (const auto& [rule, count] : j["revisions"].items()) {
      if (policy.empty()) {
        EXPECT_TRUE(rule == "obstacle" || rule == "interaction_recovery") << rule;
      }
    }
  }
}

// embert health, info and stats: tables, JSON on stdout, and the exit codes
TEST_F(EndToEnd, HealthInfoAndStatsSayWhatTheDaemonsServe) {
  CommandResult health = RunCommand(Client({"health", "--server", *agent_sock_, "--sim", *sim_sock_}));
  EXPECT_EQ(health.exit_code, 0) << health.err << health.out;
  EXPECT_NE(health.out.find("embertd"), std::string::npos) << health.out;
  EXPECT_NE(health.out.find("SERVING"), std::string::npos) << health.out;
  CommandResult json =
      RunCommand(Client({"health", "--server", *agent_sock_, "--sim", *sim_sock_, "--json", "-"}));
  ASSERT_EQ(json.exit_code, 0) << json.err;
  nlohmann::json h = nlohmann::json::parse(json.out);
  EXPECT_EQ(h["embertd"]["status"], "SERVING");
  EXPECT_EQ(h["embert-sim"]["status"], "SERVING");
  // a daemon that is not there: exit 1, and the message says where it was looked for
  const std::string nowhere = "unix:" + *dir_ + "/nobody.sock";
  CommandResult down =
      RunCommand(Client({"health", "--server", nowhere, "--sim", "", "--connect-timeout-s", "1"}));
  EXPECT_EQ(down.exit_code, 1);
  EXPECT_NE(down.out.find("UNREACHABLE"), std::string::npos) << down.out;

  CommandResult info = RunCommand(Client({"info", "--server", *agent_sock_, "--json", "-"}));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  nlohmann::json i = nlohmann::json::parse(info.out);
  EXPECT_EQ(i["default_policy"], "embert");
  EXPECT_EQ(i["actions"].size(), 13u);
  EXPECT_EQ(i["policy_options"]["obstacle"], "on");
  CommandResult table = RunCommand(Client({"info", "--server", *agent_sock_}));
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("default policy         embert"), std::string::npos) << table.out;

  CommandResult stats = RunCommand(Client({"stats", "--server", *agent_sock_, "--json", "-"}));
  ASSERT_EQ(stats.exit_code, 0) << stats.err;
  EXPECT_TRUE(nlohmann::json::parse(stats.out).contains("step_latency"));
  // a usage error exits 2
  EXPECT_EQ(RunCommand(Client({"stats", "--no-such-flag"})).exit_code, 2);
  EXPECT_EQ(RunCommand(Client({"eval", "--annotations", "some"})).exit_code, 2);
}

// a random model runs episodes to their end: the failure limit, and the step limit
TEST_F(EndToEnd, RandomModelEpisodesReachTheLimits) {
  std::map<std::string, int> ends;
  int chosen = 0;  // interactions on a chosen detection
  const std::vector<std::vector<std::string>> runs = {
      {"--task", kLookAt}, {"--task", kLookAt, "--annotation", "1"}, {"--task", kLookAt, "--max-steps", "4"}};
  for (size_t k = 0; k < runs.size(); ++k) {
    const std::string json = absl::StrCat(*dir_, "/run", k, ".json");
    std::vector<std::string> args = {"run", "--server", *agent_sock_, "--sim", *sim_sock_, "--json", json};
    args.insert(args.end(), runs[k].begin(), runs[k].end());
    CommandResult r = RunCommand(Client(args));
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    EXPECT_NE(r.out.find("result:"), std::string::npos);
    nlohmann::json j = nlohmann::json::parse(ReadFile(json));
    EXPECT_EQ(ValidateTrajectoryJson(j), "") << j.dump(2);
    const std::string end = j["end_reason"];
    ends[end]++;
    int failed = 0;
    for (const auto& s : j["trajectory"]) {
      failed += s["success"].get<bool>() ? 0 : 1;
      // --json names what the agent saw: the navigation target and the front view's objects
      if (s["nav_view"].get<int>() >= 0) {
        EXPECT_NE(s["nav_target"], "") << s.dump();
      }
      const int d = s["detection"].get<int>();
      if (d < 0) continue;
      ++chosen;
      ASSERT_LT(d, static_cast<int>(s["candidates"].size())) << s.dump();
      EXPECT_TRUE(std::isfinite(s["object_logit"].get<double>())) << s.dump();
      // the simulator resolves the chosen detection's mask to that detection's object
      if (s["success"].get<bool>()) {
        EXPECT_EQ(s["target"], s["candidates"][d]) << s.dump();
      }
    }
    EXPECT_EQ(j["failures"].get<int>(), failed);
    if (end == "max_failures") {
      EXPECT_EQ(failed, 10);
    }
    if (k == 2) {
      EXPECT_EQ(end, "max_steps") << j.dump(2);
      EXPECT_EQ(j["steps"].get<int>(), 4);
    }
  }
  // the random model fails interactions until the 10-failure limit ends the episode
  EXPECT_GE(ends["max_failures"], 1);
  EXPECT_GE(ends["max_steps"], 1);
  EXPECT_GT(chosen, 0);
}

// one frame per Act (the final Stop included), MP4 that decodes, and trajectory.json
TEST_F(EndToEnd, RecordingHasOneFramePerStep) {
  const std::string rec = *dir_ + "/rec";
  CommandResult r = RunCommand(Client({"run", "--task", kLookAt, "--server", *agent_sock_, "--sim",
                                       *sim_sock_, "--record", rec, "--max-steps", "12"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string episode_dir;
  for (const auto& d : std::filesystem::directory_iterator(rec)) episode_dir = d.path().string();
  ASSERT_FALSE(episode_dir.empty());
  nlohmann::json j = nlohmann::json::parse(ReadFile(episode_dir + "/trajectory.json"));
  EXPECT_EQ(ValidateTrajectoryJson(j), "");
  const size_t steps = j["trajectory"].size();
  ASSERT_GT(steps, 0u);
  int frames = 0;
  if (std::filesystem::exists(episode_dir + "/episode.mp4")) {
    cv::VideoCapture video(episode_dir + "/episode.mp4");
    ASSERT_TRUE(video.isOpened());
    cv::Mat frame;
    while (video.read(frame)) {
      EXPECT_EQ(frame.cols, 600);
      ++frames;
    }
  } else {
    for (const auto& f : std::filesystem::directory_iterator(episode_dir + "/frames")) {
      frames += f.path().extension() == ".png";
    }
  }
  EXPECT_EQ(static_cast<size_t>(frames), steps);

  // the expert's recording as PNG frames
  const std::string png = *dir_ + "/rec_png";
  r = RunCommand(Client({"run", "--task", kLookAt, "--agent", "expert", "--sim", *sim_sock_, "--record", png,
                         "--record-format", "png", "--quiet"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("SUCCESS"), std::string::npos) << r.out;
}

TEST_F(EndToEnd, UnreachableDaemonIsAClearError) {
  CommandResult r = RunCommand(Client(
      {"run", "--task", kLookAt, "--sim", "unix:" + *dir_ + "/nobody.sock", "--connect-timeout-s", "1"}));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("embert-sim is not reachable"), std::string::npos) << r.err;
  r = RunCommand(Client({"run", "--task", kLookAt, "--sim", *sim_sock_, "--server",
                         "unix:" + *dir_ + "/nobody.sock", "--connect-timeout-s", "1"}));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("embertd is not reachable"), std::string::npos) << r.err;
  r = RunCommand(Client({"eval", "--sim", *sim_sock_, "--server", "no-port-here"}));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("neither host:port nor unix:/path"), std::string::npos) << r.err;
}

// the simulator dies mid-evaluation: the client says so and exits non-zero; a
// restarted simulator on the same socket serves again
TEST_F(EndToEnd, RestartedDaemonIsReported) {
  const std::string sock = "unix:" + *dir_ + "/restart.sock";
  auto sim = StartSim(sock);
  ASSERT_TRUE(sim.ok()) << sim.status();
  Background eval(Client(
      {"eval", "--agent", "expert", "--limit", "8", "--jobs", "1", "--sim", sock, "--retry-budget-s", "2"}));
  absl::SleepFor(absl::Milliseconds(1500));
  sim->Stop(SIGKILL);
  CommandResult r = eval.Wait();
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("embert-sim"), std::string::npos) << r.err;

  auto again = StartSim(sock);
  ASSERT_TRUE(again.ok()) << again.status();
  r = RunCommand(Client({"run", "--task", kLookAt, "--agent", "expert", "--sim", sock, "--quiet"}));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(again->Stop(SIGTERM), 0);
}

}  // namespace
}  // namespace embert::e2e
