// Fuzz target for embert.v1.Simulator: embert-sim's real server runs in this
// process (SimServer on a Unix socket, one render thread on EGL, headless
// llvmpipe where there is no GPU; the ALFRED data of scripts/setup; a tokens
// file with two tenants; a state_dir). Every handler runs, those that render
// too (CreateEpisode, Act, GetObservation): rendering is where a request's
// mask and ids meet the world. Each input is a sequence of calls
// (fuzz_target.h SplitCalls): the method byte's low bits pick ListTasks,
// CreateEpisode, Act, GetObservation, CloseEpisode or GetExpertAction; bit 7
// sends the call as the second tenant. The first tenant's base episode (an
// ALFRED valid_seen task) is at step 0 when an input starts: it is rebuilt
// after an input that acted on or closed it. Its id replaces kIdPlaceholder
// in each request; episodes the input opens are closed after it.
//
// Findings besides crashes: a hang, UNKNOWN or UNIMPLEMENTED, an overlong
// error message, an OK reply that does not parse, the second tenant reaching
// the first's episode, an episode left open.
#include <memory>

#include "fuzz_target.h"
#include "service_call.h"
#include "sim_daemon.h"

namespace {

namespace v1 = embert::v1;
using embert::fuzz::CallRaw;
using embert::fuzz::CheckAnswer;

constexpr size_t kMaxCalls = 8;
constexpr const char* kMethods[] = {"ListTasks",      "CreateEpisode", "Act",
                                    "GetObservation", "CloseEpisode",  "GetExpertAction"};
enum Method { kList, kCreate, kAct, kObserve, kClose, kExpert };
embert::fuzz::SimDaemon* simd = nullptr;
std::string* base = nullptr;  // the base episode's id; "" when it must be opened again

std::unique_ptr<google::protobuf::Message> ReplyOf(int method) {
  switch (method) {
    case kList:
      return std::make_unique<v1::ListTasksResponse>();
    case kCreate:
      return std::make_unique<v1::CreateEpisodeResponse>();
    case kAct:
      return std::make_unique<v1::ActResponse>();
    case kObserve:
      return std::make_unique<v1::Observation>();
    case kClose:
      return std::make_unique<v1::CloseEpisodeResponse>();
    default:
      return std::make_unique<v1::GetExpertActionResponse>();
  }
}

std::string Call(int method, const std::string& bytes, int tenant, google::protobuf::Message* reply) {
  const std::string name = std::string("/embert.v1.Simulator/") + kMethods[method];
  auto got = CallRaw(*simd->channel, name, bytes, embert::fuzz::kTenantTokens[tenant]);
  CheckAnswer(name, got, reply);
  return got.status.ok() ? "" : got.status.error_message() + " ";
}

void OpenBase() {
  v1::CreateEpisodeRequest r;
  r.mutable_task()->set_alfred(embert::fuzz::kBaseTask);
  v1::CreateEpisodeResponse created;
  const std::string error = Call(kCreate, r.SerializeAsString(), 0, &created);
  FUZZ_CHECK(error.empty(), "the base episode cannot be opened: %s", error.c_str());
  *base = created.episode_id();
}

void Close(const std::string& id, int tenant) {
  v1::CloseEpisodeRequest r;
  r.set_episode_id(id);
  v1::CloseEpisodeResponse closed;
  Call(kClose, r.SerializeAsString(), tenant, &closed);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  embert::fuzz::QuietLogs();
  simd = embert::fuzz::StartSimDaemon(embert::fuzz::ScratchDir("sim")).release();
  base = new std::string;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (base->empty()) OpenBase();
  std::vector<std::pair<std::string, int>> opened;
  for (embert::fuzz::FramedCall& call : embert::fuzz::SplitCalls(data, size, kMaxCalls)) {
    const int method = call.method % 6, tenant = call.method >> 7;
    embert::fuzz::ReplaceAll(&call.bytes, embert::fuzz::kIdPlaceholder, *base);
    // the world of the base episode may change: the next input gets a fresh one
    if (tenant == 0 && (method == kAct || method == kClose)) opened.emplace_back(*base, 0);
    std::unique_ptr<google::protobuf::Message> reply = ReplyOf(method);
    const std::string error = Call(method, call.bytes, tenant, reply.get());
    FUZZ_CHECK(!embert::fuzz::ExpectAccepted() || tenant == 1 || error.empty(), "a seed's %s is refused: %s",
               kMethods[method], error.c_str());
    if (!error.empty()) continue;
    FUZZ_CHECK(tenant == 0 || (method != kAct && method != kObserve && method != kClose && method != kExpert),
               "the second tenant's %s reached an episode it does not own", kMethods[method]);
    if (method == kCreate) {
      opened.emplace_back(static_cast<v1::CreateEpisodeResponse&>(*reply).episode_id(), tenant);
    }
  }
  bool base_closed = false;
  for (const auto& [id, tenant] : opened) {
    if (id == *base && base_closed) continue;
    base_closed = base_closed || id == *base;
    Close(id, tenant);
  }
  if (base_closed) base->clear();
  const int left = simd->server->service().registry().size() - (base->empty() ? 0 : 1);
  FUZZ_CHECK(left == 0, "%d episodes are still open after every one opened was closed", left);
  return 0;
}
