// Fuzz target for embert.v1.Agent: embertd's real server runs in this process
// (EmbertServer on a Unix socket, the tiny fuzz model, a tokens file with two
// tenants, a state_dir with durability = interval), and each input is a
// sequence of calls (fuzz_target.h SplitCalls). The method byte's low bits
// pick CreateSession, Step, CloseSession, GetSession, GetModelInfo or
// GetStats; bit 7 sends the call as the second tenant. Before the calls the
// first tenant opens a session, whose id replaces kIdPlaceholder in each
// request; after them every session opened is closed.
//
// Findings besides crashes: a hang, UNKNOWN or UNIMPLEMENTED, an overlong
// error message, an OK reply that does not parse, a non-finite number in an
// OK Step, the second tenant reaching the first's session, a session left
// open.
#include <cmath>
#include <memory>

#include "agent_daemon.h"
#include "fuzz_target.h"
#include "service_call.h"

namespace {

namespace v1 = embert::v1;
using embert::fuzz::CallRaw;
using embert::fuzz::CheckAnswer;

constexpr size_t kMaxCalls = 8;
constexpr const char* kMethods[] = {"CreateSession", "Step",         "CloseSession",
                                    "GetSession",    "GetModelInfo", "GetStats"};
enum Method { kCreate, kStep, kClose, kGet, kModelInfo, kStats };

embert::fuzz::AgentDaemon* agentd = nullptr;

std::unique_ptr<google::protobuf::Message> ReplyOf(int method) {
  switch (method) {
    case kCreate:
      return std::make_unique<v1::CreateSessionResponse>();
    case kStep:
      return std::make_unique<v1::StepResponse>();
    case kClose:
      return std::make_unique<v1::CloseSessionResponse>();
    case kGet:
      return std::make_unique<v1::SessionInfo>();
    case kModelInfo:
      return std::make_unique<v1::ModelInfo>();
    default:
      return std::make_unique<v1::ServerStats>();
  }
}

std::string OpenSession(int tenant) {
  auto got =
      CallRaw(*agentd->channel, "/embert.v1.Agent/CreateSession",
              embert::fuzz::BaseSessionRequest().SerializeAsString(), embert::fuzz::kTenantTokens[tenant]);
  v1::CreateSessionResponse created;
  FUZZ_CHECK(got.status.ok() && created.ParseFromString(got.response),
             "the base session cannot be opened: %s", got.status.error_message().c_str());
  return created.session_id();
}

void Close(const std::string& id, int tenant) {
  v1::CloseSessionRequest r;
  r.set_session_id(id);
  CallRaw(*agentd->channel, "/embert.v1.Agent/CloseSession", r.SerializeAsString(),
          embert::fuzz::kTenantTokens[tenant]);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  embert::fuzz::QuietLogs();
  agentd = embert::fuzz::StartAgentDaemon(embert::fuzz::ScratchDir("agent")).release();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string base = OpenSession(0);
  std::vector<std::pair<std::string, int>> opened = {{base, 0}};
  for (embert::fuzz::FramedCall& call : embert::fuzz::SplitCalls(data, size, kMaxCalls)) {
    const int method = call.method % 6, tenant = call.method >> 7;
    embert::fuzz::ReplaceAll(&call.bytes, embert::fuzz::kIdPlaceholder, base);
    const std::string name = std::string("/embert.v1.Agent/") + kMethods[method];
    auto got = CallRaw(*agentd->channel, name, call.bytes, embert::fuzz::kTenantTokens[tenant]);
    std::unique_ptr<google::protobuf::Message> reply = ReplyOf(method);
    CheckAnswer(name, got, reply.get());
    FUZZ_CHECK(!embert::fuzz::ExpectAccepted() || tenant == 1 || got.status.ok(),
               "a seed's %s is refused: %s", kMethods[method], got.status.error_message().c_str());
    if (!got.status.ok()) continue;
    FUZZ_CHECK(tenant == 0 || (method != kStep && method != kClose && method != kGet),
               "the second tenant's %s reached a session it does not own", kMethods[method]);
    if (method == kCreate) {
      opened.emplace_back(static_cast<v1::CreateSessionResponse&>(*reply).session_id(), tenant);
    }
    if (method == kStep) embert::fuzz::CheckFinite(static_cast<v1::StepResponse&>(*reply), "an OK Step");
  }
  for (const auto& [id, tenant] : opened) Close(id, tenant);
  const int left = agentd->server->service().registry().size();
  FUZZ_CHECK(left == 0, "%d sessions are still open after every one opened was closed", left);
  return 0;
}
