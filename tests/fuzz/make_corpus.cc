// Writes the fuzz targets' seed corpus (tests/fuzz/corpus/TARGET/) from real
// inputs: requests as the client sends them (the services' seeds follow the
// simulator's expert, with its real masks), state_dir logs written by the
// daemons themselves after real calls, the tiny model's config.json, ALFRED
// trajectories, generated tasks and layout files.
//   embert_fuzz_make_corpus OUT_DIR
#include <filesystem>
#include <random>

#include "absl/strings/str_cat.h"
#include "agent_daemon.h"
#include "embert/client/random_panorama.h"
#include "embert/model/config.h"
#include "embert/model/safetensors.h"
#include "embert/policy/options.h"
#include "embert/rpc/record_log.h"
#include "embert/server/config.h"
#include "embert/sim/alfred.h"
#include "embert/sim/procgen/generate.h"
#include "embert/sim/procgen/traj_json.h"
#include "fuzz_target.h"
#include "service_call.h"
#include "sim_daemon.h"

namespace embert::fuzz {
namespace {

namespace fs = std::filesystem;
using Calls = std::vector<FramedCall>;

struct Corpus {
  std::string root;
  void Write(const std::string& target, const std::string& name, const std::string& bytes) const {
    fs::create_directories(root + "/" + target);
    FUZZ_CHECK(WriteFileBytes(root + "/" + target + "/" + name, bytes), "cannot write %s/%s", target.c_str(),
               name.c_str());
  }
  void Copy(const std::string& target, const std::string& name, const std::string& from) const {
    const std::string bytes = rpc::ReadFileBytes(from);
    FUZZ_CHECK(!bytes.empty(), "%s is empty or missing", from.c_str());
    Write(target, name, bytes);
  }
};

FramedCall Of(int method, const google::protobuf::Message& m) {
  return {static_cast<uint8_t>(method), m.SerializeAsString()};
}

// the one log file a state_dir's folder holds
std::string OnlyLog(const std::string& folder) {
  std::vector<std::string> logs;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (e.path().extension() == ".log") logs.push_back(e.path().string());
  }
  FUZZ_CHECK(logs.size() == 1, "%zu logs in %s", logs.size(), folder.c_str());
  return logs[0];
}

v1::StepRequest StepOf(const std::string& id, const client::PanoramaShape& shape, uint64_t seed) {
  std::mt19937_64 rng(seed);
  v1::StepRequest r;
  r.set_session_id(id);
  *r.mutable_panorama() = client::RandomPanorama(shape, rng, seed % 2 == 0);
  return r;
}

v1::CreateSessionRequest CreateOf(const std::string& policy) {
  v1::CreateSessionRequest r;
  r.set_goal("put a clean mug in the coffee machine.");
  r.add_instructions("turn around and walk to the sink.");
  r.add_instructions("pick up the mug.");
  r.mutable_options()->set_policy(policy);
  r.mutable_options()->set_idle_timeout_s(30);
  return r;
}

// the action the base session takes at its first step on `first`, through the daemon
v1::Action FirstAction(AgentDaemon& d, v1::StepRequest first) {
  auto created = CallRaw(*d.channel, "/embert.v1.Agent/CreateSession",
                         BaseSessionRequest().SerializeAsString(), kTenantTokens[0]);
  v1::CreateSessionResponse session;
  FUZZ_CHECK(created.status.ok() && session.ParseFromString(created.response), "CreateSession: %s",
             created.status.error_message().c_str());
  first.set_session_id(session.session_id());
  auto stepped = CallRaw(*d.channel, "/embert.v1.Agent/Step", first.SerializeAsString(), kTenantTokens[0]);
  v1::StepResponse response;
  FUZZ_CHECK(stepped.status.ok() && response.ParseFromString(stepped.response), "Step: %s",
             stepped.status.error_message().c_str());
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  CallRaw(*d.channel, "/embert.v1.Agent/CloseSession", close.SerializeAsString(), kTenantTokens[0]);
  return response.action();
}

void AgentRequestSeeds(const Corpus& out, AgentDaemon& d, const client::PanoramaShape& shape) {
  enum { kCreate, kStep, kClose, kGet, kModelInfo, kStats };
  v1::StepRequest first = StepOf(kIdPlaceholder, shape, 1), second = StepOf(kIdPlaceholder, shape, 2);
  first.set_step(0);
  second.set_step(1);
  // the second step reports that the first's action failed
  second.mutable_last_action_result()->set_action(FirstAction(d, first));
  second.mutable_last_action_result()->set_success(false);
  second.mutable_last_action_result()->set_error_message("it did not work");
  second.set_include_tensors(true);
  v1::GetSessionRequest get;
  get.set_session_id(kIdPlaceholder);
  v1::CloseSessionRequest close;
  close.set_session_id(kIdPlaceholder);
  out.Write("agent_requests", "steps", JoinCalls({Of(kStep, first), Of(kStep, second), Of(kGet, get)}));
  out.Write("agent_requests", "retried_step", JoinCalls({Of(kStep, first), Of(kStep, first)}));
  out.Write("agent_requests", "step_then_close",
            JoinCalls({Of(kStep, StepOf(kIdPlaceholder, shape, 3)), Of(kClose, close)}));
  out.Write("agent_requests", "info",
            JoinCalls({Of(kModelInfo, v1::GetModelInfoRequest()), Of(kStats, v1::GetStatsRequest())}));
  v1::CreateSessionRequest custom = CreateOf("embert");
  for (const policy::OptionKey& k : policy::OptionKeys()) {
    (*custom.mutable_options()->mutable_policy_options())[std::string(k.key)] =
        k.boolean ? "off" : std::to_string(k.hi);
    if (custom.options().policy_options_size() == 2) break;
  }
  out.Write("agent_requests", "create", JoinCalls({Of(kCreate, CreateOf("guided")), Of(kCreate, custom)}));
  // the second tenant (bit 7) on the first's session
  out.Write("agent_requests", "other_tenant",
            JoinCalls({Of(0x80 | kStep, first), Of(0x80 | kGet, get), Of(0x80 | kClose, close),
                       Of(0x80 | kCreate, CreateOf("network"))}));
}

// a session created and stepped through the daemon: its state_dir log, after 1 and after 4 steps
void SessionLogSeeds(const Corpus& out, AgentDaemon& d, const client::PanoramaShape& shape) {
  auto created = CallRaw(*d.channel, "/embert.v1.Agent/CreateSession", CreateOf("embert").SerializeAsString(),
                         kTenantTokens[0]);
  v1::CreateSessionResponse session;
  FUZZ_CHECK(created.status.ok() && session.ParseFromString(created.response), "CreateSession: %s",
             created.status.error_message().c_str());
  for (uint64_t step = 0; step < 4; ++step) {
    auto stepped =
        CallRaw(*d.channel, "/embert.v1.Agent/Step",
                StepOf(session.session_id(), shape, 10 + step).SerializeAsString(), kTenantTokens[0]);
    FUZZ_CHECK(stepped.status.ok(), "Step: %s", stepped.status.error_message().c_str());
    if (step == 0 || step == 3) {
      out.Copy("session_log", absl::StrCat("after_", step + 1, "_steps.log"),
               OnlyLog(d.state_dir + "/sessions"));
    }
  }
}

enum SimMethod { kList, kCreateEpisode, kAct, kObserve, kCloseEpisode, kExpert };

template <typename Response>
Response SimCall(SimDaemon& d, SimMethod method, const google::protobuf::Message& request) {
  static const char* kNames[] = {"ListTasks",      "CreateEpisode", "Act",
                                 "GetObservation", "CloseEpisode",  "GetExpertAction"};
  auto got = CallRaw(*d.channel, std::string("/embert.v1.Simulator/") + kNames[method],
                     request.SerializeAsString(), kTenantTokens[0]);
  Response r;
  FUZZ_CHECK(got.status.ok() && r.ParseFromString(got.response), "%s: %s", kNames[method],
             got.status.error_message().c_str());
  return r;
}

// the expert's first `n` actions on a fresh base episode, as the agent sends them
std::vector<v1::ActRequest> FollowExpert(const Corpus& out, SimDaemon& d, int n) {
  v1::CreateEpisodeRequest create;
  create.mutable_task()->set_alfred(kBaseTask);
  const std::string id = SimCall<v1::CreateEpisodeResponse>(d, kCreateEpisode, create).episode_id();
  out.Copy("episode_log", "created.log", OnlyLog(d.state_dir + "/episodes"));
  std::vector<v1::ActRequest> acts;
  for (int i = 0; i < n; ++i) {
    v1::GetExpertActionRequest ask;
    ask.set_episode_id(id);
    const auto expert = SimCall<v1::GetExpertActionResponse>(d, kExpert, ask);
    v1::ActRequest act;
    act.set_episode_id(id);
    act.set_action(expert.action());
    // the mask where the front view shows the target, its id where it does not
    if (expert.mask().rle_size() > 0) {
      *act.mutable_mask() = expert.mask();
    } else {
      act.set_object_id(expert.object_id());
    }
    act.set_step(static_cast<uint32_t>(i));
    const auto acted = SimCall<v1::ActResponse>(d, kAct, act);
    FUZZ_CHECK(acted.result().success(), "the expert's step %d failed: %s", i,
               acted.result().error_message().c_str());
    act.set_episode_id(kIdPlaceholder);
    acts.push_back(act);
  }
  out.Copy("episode_log", absl::StrCat("after_", n, "_expert_acts.log"), OnlyLog(d.state_dir + "/episodes"));
  return acts;
}

void SimRequestSeeds(const Corpus& out, SimDaemon& d) {
  const std::vector<v1::ActRequest> acts = FollowExpert(out, d, 7);
  Calls expert;
  for (const v1::ActRequest& a : acts) expert.push_back(Of(kAct, a));
  out.Write("sim_requests", "expert_path", JoinCalls(expert));
  out.Write("sim_requests", "retried_act", JoinCalls({Of(kAct, acts[0]), Of(kAct, acts[0])}));
  v1::GetObservationRequest observe;
  observe.set_episode_id(kIdPlaceholder);
  observe.set_include_frames(true);
  v1::GetExpertActionRequest ask;
  ask.set_episode_id(kIdPlaceholder);
  v1::CloseEpisodeRequest close;
  close.set_episode_id(kIdPlaceholder);
  out.Write("sim_requests", "observe", JoinCalls({Of(kObserve, observe), Of(kExpert, ask)}));
  out.Write("sim_requests", "act_then_close", JoinCalls({Of(kAct, acts[0]), Of(kCloseEpisode, close)}));
  v1::ListTasksRequest alfred, generated, typed;
  alfred.set_split("valid_seen");
  alfred.set_limit(3);
  generated.set_split("generated/train");
  generated.set_seed(3);
  generated.set_limit(2);
  typed.set_split("valid_seen");
  typed.set_task_type("pick_and_place_simple");
  typed.set_offset(10);
  typed.set_limit(2);
  out.Write("sim_requests", "list", JoinCalls({Of(kList, alfred), Of(kList, generated), Of(kList, typed)}));
  v1::CreateEpisodeRequest gen, alf;
  gen.mutable_task()->mutable_generated()->set_split("train");
  gen.mutable_task()->mutable_generated()->set_seed(7);
  alf.mutable_task()->set_alfred(kBaseTask);
  alf.set_annotation(1);
  alf.set_include_frames(true);
  alf.mutable_options()->set_max_steps(20);
  alf.mutable_options()->set_include_labels(true);
  out.Write("sim_requests", "create", JoinCalls({Of(kCreateEpisode, gen), Of(kCreateEpisode, alf)}));
  out.Write("sim_requests", "other_tenant",
            JoinCalls({Of(0x80 | kAct, acts[0]), Of(0x80 | kObserve, observe), Of(0x80 | kExpert, ask),
                       Of(0x80 | kCloseEpisode, close)}));
}

std::string Int64s(uint8_t frame, std::initializer_list<int64_t> values) {
  std::string out(1, static_cast<char>(frame));
  if (frame % 2 == 1) out += std::string("\x3f\x1f", 2);  // a 64 x 32 frame
  for (int64_t v : values) out.append(reinterpret_cast<const char*>(&v), 8);
  return out;
}

std::string Npy(const std::string& dict, const std::string& payload) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header + payload;
}

void FileSeeds(const Corpus& out, const std::string& model_dir) {
  const std::string alfred = sim::DefaultAlfredRoot();
  out.Copy("model_config", "tiny.json", model_dir + "/config.json");
  model::ModelConfig c;
  c.actions = model::ModelConfig::AlfredActions();
  out.Write("model_config", "defaults.json", model::ModelConfigToJson(c));
  server::ServerConfig sc;
  out.Write("daemon_config", "defaults.json", server::ServerConfigToJson(sc));
  sc.listen = {"unix:/run/embertd/embertd.sock", "0.0.0.0:50051"};
  sc.model_dir = "/var/lib/embert/models/small";
  sc.state_dir = "/var/lib/embert/state";
  sc.durability = "interval";
  sc.policy_options = {std::string(policy::OptionKeys()[0].key) + "=off"};
  sc.tenant_max_sessions = 8;
  out.Write("daemon_config", "service.json", server::ServerConfigToJson(sc));
  out.Copy("daemon_config", "tokens", WriteTokensFile(ScratchDir("corpus_tokens")));
  model::SafetensorsWriter w;
  const std::vector<float> v = {1, 2, 3, 4, 5, 6};
  w.Add("embert.bert.embeddings.LayerNorm.weight", {2, 3}, v);
  w.AddRaw("half", model::DType::kF16, {2}, std::string(4, '\x3c'));
  w.AddRaw("bf", model::DType::kBF16, {1, 2}, std::string(4, '\x3f'));
  w.SetMetadata("format", "pt");
  out.Write("safetensors", "three_dtypes.safetensors", w.Serialize());
  out.Write("safetensors", "empty.safetensors", model::SafetensorsWriter().Serialize());
  out.Write("record_log", "three_records",
            rpc::FrameRecord("a payload") + rpc::FrameRecord("") + rpc::FrameRecord(std::string(40, '\x07')));
  out.Write("mask_rle", "runs", Int64s(0, {100, 20, 400, 20, 89990, 10}));
  out.Write("mask_rle", "small_frame", Int64s(1, {0, 64, 100, 28, 2000, 48}));
  out.Write("mask_rle", "empty", Int64s(0, {}));
  out.Copy("npy", "FloorPlan414-layout.npy", alfred + "/layouts/FloorPlan414-layout.npy");
  out.Write("npy", "int32.npy",
            Npy("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }", std::string(12, '\1')));
  out.Write("npy", "scalar.npy",
            Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", std::string(8, '\0')));
  out.Copy("traj_data", "pick_and_place_simple.json",
           alfred + "/json_2.1.0/" + kBaseTask + "/traj_data.json");
  // the smallest of a few generated tasks: its file is still ~30 KB
  std::string smallest;
  for (int i = 0; i < 6; ++i) {
    auto t = sim::procgen::GenerateTask(sim::procgen::Split::kTrain, 31, i);
    FUZZ_CHECK(t.ok(), "%s", t.status().ToString().c_str());
    const std::string json = sim::procgen::ToTrajJson(*t);
    if (smallest.empty() || json.size() < smallest.size()) smallest = json;
  }
  out.Write("traj_json", "generated_train.json", smallest);
}

int Main(const std::string& root) {
  QuietLogs();
  const Corpus out{root};
  std::unique_ptr<AgentDaemon> agent = StartAgentDaemon(ScratchDir("corpus_agent"));
  const model::ModelConfig& mc = agent->model->config();
  client::PanoramaShape shape;
  shape.feature_dim = mc.visual_feature_dim;
  for (int v = 0; v < 4; ++v)
    shape.max_per_view[static_cast<size_t>(v)] = mc.objects_per_view[static_cast<size_t>(v)];
  AgentRequestSeeds(out, *agent, shape);
  SessionLogSeeds(out, *agent, shape);
  std::unique_ptr<SimDaemon> sim = StartSimDaemon(ScratchDir("corpus_sim"));
  SimRequestSeeds(out, *sim);
  FileSeeds(out, FuzzModelDir());
  out.Copy("record_log", "episode_created.log", root + "/episode_log/created.log");
  std::printf("wrote the seed corpus under %s\n", root.c_str());
  return 0;
}

}  // namespace
}  // namespace embert::fuzz

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR (tests/fuzz/corpus)\n", argv[0]);
    return 2;
  }
  return embert::fuzz::Main(argv[1]);
}
