// Security end to end: embertd and embert-sim as real processes on TCP with
// TLS (and mutual TLS) and bearer tokens, reached through the client's own
// channels (client/channel.h) and the embert binary.
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "daemon.h"
#include "embert/client/channel.h"
#include "embert/client/random_panorama.h"
#include "embert/v1/agent.grpc.pb.h"
#include "embert/v1/sim.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace embert::e2e {
namespace {

constexpr const char* kLookAt =
    "valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/trial_T20190909_044715_250790";
constexpr const char* kAlice = "alice-token-3f9a";
constexpr const char* kBob = "bob-token-77c1";

int Shell(const std::string& command) { return std::system(command.c_str()); }

// A CA, a server certificate for 127.0.0.1/localhost and a client certificate, all signed by it.
void MakeCertificates(const std::string& dir) {
  const std::string ec = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  const std::string cmd = absl::StrCat(
      "set -e; cd ", dir, "; exec >openssl.log 2>&1; ", "openssl req -x509 ", ec,
      " -keyout ca.key -out ca.pem -days 2 -subj /CN=embert-test-ca; ",
      "printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > server.ext; ", "openssl req ", ec,
      " -keyout server.key -out server.csr -subj /CN=localhost; ",
      "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem -days 2 "
      "-extfile server.ext; ",
      "openssl req ", ec, " -keyout client.key -out client.csr -subj /CN=embert-test-client; ",
      "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out client.pem -days 2; ",
      // a second CA the servers do not trust
      "openssl req -x509 ", ec, " -keyout other.key -out other.pem -days 2 -subj /CN=other-ca");
  ASSERT_EQ(Shell(cmd), 0) << ReadFile(dir + "/openssl.log");
}

// The tokens file's digests come from coreutils' sha256sum, not from our own code.
void WriteTokensFile(const std::string& path,
                     const std::vector<std::pair<std::string, std::string>>& tenants) {
  std::string cmd =
      absl::StrCat("set -e; : > ", path, ".tmp; echo '# tenants of the test' >> ", path, ".tmp; ");
  for (const auto& [name, token] : tenants) {
    absl::StrAppend(&cmd, "printf '%s %s\\n' ", name, " \"$(printf %s '", token,
                    "' | sha256sum | cut -d' ' -f1)\" >> ", path, ".tmp; ");
  }
  absl::StrAppend(&cmd, "mv ", path, ".tmp ", path);
  ASSERT_EQ(Shell(cmd), 0);
}

class Security : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(FreshDir("security"));
    MakeCertificates(*dir_);
    WriteTokensFile(*dir_ + "/tokens", {{"alice", kAlice}, {"bob", kBob}});
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(*dir_); }

  static std::string Path(const std::string& name) { return *dir_ + "/" + name; }

  static std::vector<std::string> Embertd(std::vector<std::string> extra) {
    std::vector<std::string> argv = {Binary("embertd"), "--model", EMBERT_SOURCE_DIR "/models/embert-small",
                                     "--threads", "1"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }
  // embertd on loopback TCP with TLS and the tokens file
  static absl::StatusOr<Daemon> SecureEmbertd(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--listen",           "127.0.0.1:0", "--tls-cert",
                                     Path("server.pem"),   "--tls-key",   Path("server.key"),
                                     "--auth-tokens-file", Path("tokens")};
    args.insert(args.end(), extra.begin(), extra.end());
    return Daemon::Start(Embertd(args));
  }

  static client::ChannelSecurity Tls(const std::string& token = "") {
    client::ChannelSecurity s;
    s.tls_ca = Path("ca.pem");
    s.token = token;
    return s;
  }
  static std::unique_ptr<v1::Agent::Stub> Agent(const std::string& address,
                                                const client::ChannelSecurity& security) {
    client::ChannelOptions options;
    options.security = &security;
    options.own_connection = true;
    auto channel = client::MakeChannel(address, options);
    EXPECT_TRUE(channel.ok()) << channel.status();
    return v1::Agent::NewStub(*channel);
  }

  static grpc::Status Create(v1::Agent::Stub& agent, v1::CreateSessionResponse* out) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::CreateSessionRequest request;
    request.set_goal("Look at the alarm clock under the lamp.");
    request.add_instructions("Turn on the lamp.");
    return agent.CreateSession(&context, request, out);
  }
  static grpc::Status Step(v1::Agent::Stub& agent, const std::string& session, v1::StepResponse* out) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::StepRequest request;
    request.set_session_id(session);
    std::mt19937_64 rng(7);
    v1::ModelInfo info;
    {
      grpc::ClientContext c;
      v1::GetModelInfoRequest r;
      grpc::Status s = agent.GetModelInfo(&c, r, &info);
      if (!s.ok()) return s;
    }
    *request.mutable_panorama() = client::RandomPanorama(client::ShapeFromModelInfo(info), rng);
    return agent.Step(&context, request, out);
  }
  static grpc::Status GetSession(v1::Agent::Stub& agent, const std::string& session) {
    grpc::ClientContext context;
    v1::GetSessionRequest request;
    request.set_session_id(session);
    v1::SessionInfo info;
    return agent.GetSession(&context, request, &info);
  }
  static grpc::Status Close(v1::Agent::Stub& agent, const std::string& session) {
    grpc::ClientContext context;
    v1::CloseSessionRequest request;
    request.set_session_id(session);
    v1::CloseSessionResponse response;
    return agent.CloseSession(&context, request, &response);
  }
  static v1::ServerStats Stats(v1::Agent::Stub& agent) {
    grpc::ClientContext context;
    v1::ServerStats stats;
    EXPECT_TRUE(agent.GetStats(&context, v1::GetStatsRequest(), &stats).ok());
    return stats;
  }

  static std::string* dir_;
};
std::string* Security::dir_ = nullptr;

TEST_F(Security, CallsWithoutAKnownTokenAreUnauthenticatedAndHealthStaysOpen) {
  auto embertd = SecureEmbertd();
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  v1::CreateSessionResponse created;
  grpc::Status s = Create(*Agent(address, Tls()), &created);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  EXPECT_NE(s.error_message().find("Bearer"), std::string::npos) << s.error_message();
  s = Create(*Agent(address, Tls("not-a-token")), &created);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(s.error_message().find("not-a-token"), std::string::npos)
      << "the token is echoed: " << s.error_message();

  // health needs no token (load balancers and probes)
  const client::ChannelSecurity tls = Tls();
  client::ChannelOptions options;
  options.security = &tls;
  auto channel = client::MakeChannel(address, options);
  ASSERT_TRUE(channel.ok());
  auto health = grpc::health::v1::Health::NewStub(*channel);
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckResponse response;
  ASSERT_TRUE(health->Check(&context, grpc::health::v1::HealthCheckRequest(), &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  ASSERT_TRUE(Create(*Agent(address, Tls(kAlice)), &created).ok());
  EXPECT_EQ(Stats(*Agent(address, Tls(kAlice))).unauthenticated(), 2u);
  health.reset();
  channel->reset();
  EXPECT_EQ(embertd->Stop(SIGTERM), 0);
}

TEST_F(Security, ATenantCannotGetStepOrCloseAnotherTenantsSession) {
  auto embertd = SecureEmbertd();
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  auto alice = Agent(address, Tls(kAlice));
  auto bob = Agent(address, Tls(kBob));
  v1::CreateSessionResponse created;
  ASSERT_TRUE(Create(*alice, &created).ok());
  const std::string id = created.session_id();
  const std::string never = std::string(32, 'a');

  // bob gets exactly the answer he would get for an id that never existed
  v1::StepResponse stepped;
  for (auto call : {+[](v1::Agent::Stub&a, const std::string&s) { return GetSession(a, s); },
                    +[](v1::Agent::Stub&a, const std::string&s) { return Close(a, s); },
                    +[](v1::Agent::Stub&a, const std::string&s) {
                      v1::StepResponse r;
                      return Step(a, s, &r);
                    }}) {
    grpc::Status theirs = call(*bob, id);
    grpc::Status nobodys = call(*bob, never);
    EXPECT_EQ(theirs.error_code(), grpc::StatusCode::NOT_FOUND) << theirs.error_message();
    EXPECT_EQ(nobodys.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(absl::StrReplaceAll(theirs.error_message(), {{id, "ID"}}),
              absl::StrReplaceAll(nobodys.error_message(), {{never, "ID"}}));
  }
  // alice's session is untouched by all of that
  ASSERT_TRUE(Step(*alice, id, &stepped).ok());
  EXPECT_EQ(stepped.step(), 0u);
  ASSERT_TRUE(GetSession(*alice, id).ok());

  // each tenant's stats show its own usage only
  v1::ServerStats mine = Stats(*alice);
  ASSERT_EQ(mine.tenants().size(), 1u);
  EXPECT_EQ(mine.tenants().at("alice").sessions_active(), 1u);
  EXPECT_EQ(mine.tenants().at("alice").steps(), 1u);
  EXPECT_EQ(Stats(*bob).tenants().count("alice"), 0u);
  ASSERT_TRUE(Close(*alice, id).ok());
  alice.reset();  // no idle connection for the graceful GOAWAY to wait on
  bob.reset();
  EXPECT_EQ(embertd->Stop(SIGTERM), 0);
  EXPECT_NE(embertd->Log().find(" tenant=alice "), std::string::npos) << embertd->Log();
}

TEST_F(Security, PerTenantSessionLimitLeavesOtherTenantsRoom) {
  auto embertd = SecureEmbertd({"--tenant-max-sessions", "2"});
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  auto alice = Agent(address, Tls(kAlice));
  v1::CreateSessionResponse created;
  ASSERT_TRUE(Create(*alice, &created).ok());
  ASSERT_TRUE(Create(*alice, &created).ok());
  grpc::Status full = Create(*alice, &created);
  EXPECT_EQ(full.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(full.error_message().find("tenant_max_sessions = 2"), std::string::npos) << full.error_message();
  EXPECT_TRUE(Create(*Agent(address, Tls(kBob)), &created).ok());
}

TEST_F(Security, PlaintextAndUntrustingClientsCannotTalkToATlsPort) {
  auto embertd = SecureEmbertd();
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  client::ChannelSecurity plain;
  plain.token = kAlice;
  v1::CreateSessionResponse created;
  EXPECT_EQ(Create(*Agent(address, plain), &created).error_code(), grpc::StatusCode::UNAVAILABLE);
  client::ChannelSecurity other = Tls(kAlice);
  other.tls_ca = Path("other.pem");  // does not verify the server's certificate
  EXPECT_EQ(Create(*Agent(address, other), &created).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(Security, MutualTlsRefusesAClientWithoutACertificate) {
  auto embertd = SecureEmbertd({"--tls-client-ca", Path("ca.pem")});
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  v1::CreateSessionResponse created;
  grpc::Status s = Create(*Agent(address, Tls(kAlice)), &created);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  client::ChannelSecurity with_cert = Tls(kAlice);
  with_cert.tls_cert = Path("client.pem");
  with_cert.tls_key = Path("client.key");
  s = Create(*Agent(address, with_cert), &created);
  EXPECT_TRUE(s.ok()) << s.error_message();
}

TEST_F(Security, TheTokensFileIsReReadOnSighupWithoutDroppingSessions) {
  const std::string tokens = Path("tokens-reload");
  WriteTokensFile(tokens, {{"alice", kAlice}});
  auto embertd = Daemon::Start(Embertd({"--listen", "127.0.0.1:0", "--tls-cert", Path("server.pem"),
                                        "--tls-key", Path("server.key"), "--auth-tokens-file", tokens}));
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  const std::string address = embertd->addresses().at(0);
  auto alice = Agent(address, Tls(kAlice));
  auto bob = Agent(address, Tls(kBob));
  v1::CreateSessionResponse created, bobs;
  ASSERT_TRUE(Create(*alice, &created).ok());
  EXPECT_EQ(Create(*bob, &bobs).error_code(), grpc::StatusCode::UNAUTHENTICATED);

  auto reloaded = [&](const std::string& event, int times) {
    for (int i = 0; i < 500; ++i) {
      std::string log = embertd->Log();
      int n = 0;
      for (size_t at = log.find(event); at != std::string::npos; at = log.find(event, at + 1)) ++n;
      if (n >= times) return true;
      absl::SleepFor(absl::Milliseconds(10));
    }
    return false;
  };
  WriteTokensFile(tokens, {{"alice", kAlice}, {"bob", kBob}});
  kill(embertd->pid(), SIGHUP);
  ASSERT_TRUE(reloaded("event=tokens_reloaded tenants=2", 1)) << embertd->Log();
  EXPECT_TRUE(Create(*bob, &bobs).ok());
  v1::StepResponse stepped;
  EXPECT_TRUE(Step(*alice, created.session_id(), &stepped).ok());

  // a broken file is refused and the table in use kept
  { std::ofstream(tokens) << "alice not-a-digest\n"; }
  kill(embertd->pid(), SIGHUP);
  ASSERT_TRUE(reloaded("event=tokens_reload_failed", 1)) << embertd->Log();
  EXPECT_NE(embertd->Log().find(tokens + ":1: the digest must be 64 hex digits"), std::string::npos);
  EXPECT_TRUE(Step(*alice, created.session_id(), &stepped).ok());
  alice.reset();
  bob.reset();
  EXPECT_EQ(embertd->Stop(SIGTERM), 0);
}

TEST_F(Security, ABadTokensFileOrTlsFileStopsStartUpNamingIt) {
  const std::string tokens = Path("tokens-bad");
  {
    std::ofstream(tokens) << "# ok\nalice " << std::string(64, 'a') << "\nbob " << std::string(64, 'a')
                          << "\n";
  }
  auto embertd = Daemon::Start(Embertd({"--listen", "127.0.0.1:0", "--auth-tokens-file", tokens}));
  ASSERT_FALSE(embertd.ok());
  EXPECT_NE(std::string(embertd.status().message()).find(tokens + ":3: tenant 'bob' has the same token"),
            std::string::npos)
      << embertd.status();
  embertd = Daemon::Start(Embertd({"--listen", "127.0.0.1:0", "--tls-cert", Path("server.pem")}));
  ASSERT_FALSE(embertd.ok());
  EXPECT_NE(std::string(embertd.status().message()).find("tls_cert is set but tls_key is not"),
            std::string::npos)
      << embertd.status();
}

TEST_F(Security, UnixSocketsAreCreatedGroupReadableOnly) {
  const std::string sock = Path("agent.sock");
  auto embertd = Daemon::Start(Embertd({"--listen", "unix:" + sock}));
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  struct stat st;
  ASSERT_EQ(stat(sock.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
}

TEST_F(Security, SimEpisodesBelongToTheirTenantAndTheCliRunsOverTls) {
  auto sim = Daemon::Start({Binary("embert-sim"), "serve", "--listen", "127.0.0.1:0", "--alfred",
                            EMBERT_ALFRED_DIR, "--platform", "surfaceless", "--tls-cert", Path("server.pem"),
                            "--tls-key", Path("server.key"), "--auth-tokens-file", Path("tokens")});
  ASSERT_TRUE(sim.ok()) << sim.status();
  const std::string sim_address = sim->addresses().at(0);
  auto stub = [&](const client::ChannelSecurity& security) {
    client::ChannelOptions options;
    options.security = &security;
    options.own_connection = true;
    return v1::Simulator::NewStub(*client::MakeChannel(sim_address, options));
  };
  const client::ChannelSecurity alice_tls = Tls(kAlice), bob_tls = Tls(kBob), anonymous = Tls();
  v1::CreateEpisodeRequest create;
  create.mutable_task()->set_alfred(kLookAt);
  v1::CreateEpisodeResponse episode;
  {
    grpc::ClientContext context;
    grpc::Status s = stub(anonymous)->CreateEpisode(&context, create, &episode);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  }
  {
    grpc::ClientContext context;
    grpc::Status s = stub(alice_tls)->CreateEpisode(&context, create, &episode);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  v1::ActRequest act;
  act.set_episode_id(episode.episode_id());
  act.set_action(v1::ACTION_MOVE_AHEAD);
  v1::ActResponse acted;
  {
    grpc::ClientContext context;
    grpc::Status s = stub(bob_tls)->Act(&context, act, &acted);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << s.error_message();
  }
  {
    grpc::ClientContext context;
    grpc::Status s = stub(alice_tls)->Act(&context, act, &acted);
    EXPECT_TRUE(s.ok()) << s.error_message();
  }

  // the embert binary, with the same flags a user gives it, runs an episode between both daemons
  auto embertd = SecureEmbertd();
  ASSERT_TRUE(embertd.ok()) << embertd.status();
  CommandResult r = RunCommand({Binary("embert"), "--tls-ca", Path("ca.pem"), "--token", kAlice, "run",
                                "--task", kLookAt, "--server", embertd->addresses().at(0), "--sim",
                                sim_address, "--max-steps", "5", "--quiet"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = RunCommand({Binary("embert"), "run", "--task", kLookAt, "--tls-ca", Path("ca.pem"), "--server",
                  embertd->addresses().at(0), "--sim", sim_address, "--max-steps", "5", "--quiet"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("embertd: this server needs a token"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace embert::e2e
