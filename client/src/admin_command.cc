// `embert health`, `embert info`, `embert stats`: what the daemons say of
// themselves, as a table or, with --json FILE (or - for stdout), as JSON in
// protobuf's canonical mapping with the proto's field names.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/episode_runner.h"
#include "embert/v1/agent.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace embert::client {
namespace {

struct AdminFlags {
  std::string server = DefaultServerAddress();
  std::string sim = DefaultSimAddress();
  std::string json;  // FILE, or "-" for stdout
  int connect_timeout_s = 5;
};

// Writes `text` to `path` ("-": stdout); false, with a message, when it cannot.
bool WriteOut(const std::string& path, const std::string& text, const char* command) {
  if (path == "-") {
    std::fputs(text.c_str(), stdout);
    std::fputs("\n", stdout);
    return true;
  }
  std::ofstream out(path);
  out << text << "\n";
  if (!out) {
    std::fprintf(stderr, "embert %s: cannot write %s\n", command, path.c_str());
    return false;
  }
  return true;
}

std::unique_ptr<v1::Agent::Stub> AgentStub(const AdminFlags& f, const char* command) {
  auto channel = ConnectService("embertd", f.server, f.connect_timeout_s);
  if (!channel.ok()) {
    std::fprintf(stderr, "embert %s: %s\n", command, std::string(channel.status().message()).c_str());
    return nullptr;
  }
  return v1::Agent::NewStub(*channel);
}

// The health of each daemon whose address is not empty: SERVING, NOT_SERVING,
// or why it could not be asked. Exit 0 when every one asked serves.
int RunHealth(const AdminFlags& f) {
  nlohmann::json j = nlohmann::json::object();
  bool all = true;
  for (const auto& [name, address] : {std::pair<std::string, std::string>("embertd", f.server),
                                      std::pair<std::string, std::string>("embert-sim", f.sim)}) {
    if (address.empty()) continue;
    std::string status;
    auto channel = ConnectService(name, address, f.connect_timeout_s);
    if (!channel.ok()) {
      status = absl::StrCat("UNREACHABLE: ", channel.status().message());
    } else {
      auto stub = grpc::health::v1::Health::NewStub(*channel);
      grpc::ClientContext ctx;
      ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(f.connect_timeout_s)));
      grpc::health::v1::HealthCheckResponse r;
      grpc::Status s = stub->Check(&ctx, grpc::health::v1::HealthCheckRequest(), &r);
      status = s.ok() ? grpc::health::v1::HealthCheckResponse::ServingStatus_Name(r.status())
                      : absl::StrCat("ERROR: ", s.error_message());
    }
    all = all && status == "SERVING";
    j[name] = {{"address", address}, {"status", status}};
    if (f.json.empty()) std::printf("%-11s %-28s %s\n", name.c_str(), address.c_str(), status.c_str());
  }
  if (!f.json.empty() && !WriteOut(f.json, j.dump(2), "health")) return 1;
  return all ? 0 : 1;
}

int RunInfo(const AdminFlags& f) {
  auto stub = AgentStub(f, "info");
  if (stub == nullptr) return 1;
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(30)));
  v1::ModelInfo info;
  grpc::Status s = stub->GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info);
  if (!s.ok()) {
    std::fprintf(stderr, "embert info: embertd: %s\n", s.error_message().c_str());
    return 1;
  }
  if (!f.json.empty()) return WriteOut(f.json, ProtoJson(info), "info") ? 0 : 1;
  const v1::ServerLimits& l = info.limits();
  std::vector<std::string> views, policies, options;
  for (uint32_t n : info.objects_per_view()) views.push_back(std::to_string(n));
  for (const std::string& p : info.policies()) policies.push_back(p);
  for (const auto& [k, v] : info.policy_options()) options.push_back(absl::StrCat(k, "=", v));
  std::sort(options.begin(), options.end());
  std::printf("%-22s %s\n", "server version", info.server_version().c_str());
  std::printf("%-22s %s\n", "model", info.model_dir().c_str());
  std::printf("%-22s %lld (%s)\n", "parameters", static_cast<long long>(info.parameter_count()),
              info.weight_dtype().c_str());
  std::printf("%-22s hidden %u, visual features %u, objects per view %s, image %ux%u, text %u tokens\n",
              "sizes", info.hidden_size(), info.visual_feature_dim(), absl::StrJoin(views, "/").c_str(),
              info.image_width(), info.image_height(), info.max_text_length());
  std::printf("%-22s %d\n", "actions", info.actions_size());
  std::printf("%-22s %u\n", "threads", info.threads());
  std::printf("%-22s %s (sessions may ask for %s%s)\n", "default policy", info.default_policy().c_str(),
              absl::StrJoin(policies, ", ").c_str(), l.policy_overrides_allowed() ? ", with overrides" : "");
  std::printf("%-22s %s\n", "policy options", absl::StrJoin(options, " ").c_str());
  std::printf("%-22s %u sessions, %llu bytes, idle %u s, batch %u within %u us, messages %llu bytes\n",
              "limits", l.max_sessions(), static_cast<unsigned long long>(l.max_session_bytes()),
              l.idle_timeout_s(), l.max_batch(), l.max_queue_delay_us(),
              static_cast<unsigned long long>(l.max_message_bytes()));
  return 0;
}

int RunStats(const AdminFlags& f) {
  auto stub = AgentStub(f, "stats");
  if (stub == nullptr) return 1;
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(30)));
  v1::ServerStats st;
  grpc::Status s = stub->GetStats(&ctx, v1::GetStatsRequest(), &st);
  if (!s.ok()) {
    std::fprintf(stderr, "embert stats: embertd: %s\n", s.error_message().c_str());
    return 1;
  }
  if (!f.json.empty()) return WriteOut(f.json, ProtoJson(st), "stats") ? 0 : 1;
  std::printf("%-22s %.1f s\n", "uptime", st.uptime_s());
  std::printf("%-22s %llu active (%llu bytes), %llu created, %llu closed, %llu expired\n", "sessions",
              static_cast<unsigned long long>(st.sessions_active()),
              static_cast<unsigned long long>(st.session_bytes()),
              static_cast<unsigned long long>(st.sessions_created()),
              static_cast<unsigned long long>(st.sessions_closed()),
              static_cast<unsigned long long>(st.sessions_expired()));
  std::printf("%-22s %llu in %llu batches\n", "steps", static_cast<unsigned long long>(st.steps()),
              static_cast<unsigned long long>(st.batches()));
  std::vector<std::string> revisions;
  for (const auto& [rule, n] : st.revisions()) revisions.push_back(absl::StrCat(rule, " ", n));
  std::sort(revisions.begin(), revisions.end());
  std::printf("%-22s %s\n", "policy revisions",
              revisions.empty() ? "none" : absl::StrJoin(revisions, ", ").c_str());
  std::printf("%-22s %llu invalid, %llu not found, %llu over capacity, %llu other step errors\n", "refusals",
              static_cast<unsigned long long>(st.invalid_requests()),
              static_cast<unsigned long long>(st.not_found()),
              static_cast<unsigned long long>(st.capacity_refusals()),
              static_cast<unsigned long long>(st.step_errors()));
  for (const auto& [name, l] :
       {std::pair<const char*, const v1::LatencySummary*>("step latency", &st.step_latency()),
        std::pair<const char*, const v1::LatencySummary*>("model latency", &st.model_latency()),
        std::pair<const char*, const v1::LatencySummary*>("queue latency", &st.queue_latency())}) {
    std::printf("%-22s n %llu  mean %.2f  p50 %.2f  p95 %.2f  p99 %.2f  max %.2f ms\n", name,
                static_cast<unsigned long long>(l->count()), l->mean_ms(), l->p50_ms(), l->p95_ms(),
                l->p99_ms(), l->max_ms());
  }
  return 0;
}

}  // namespace

std::string ProtoJson(const google::protobuf::Message& message) {
  std::string text;
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = true;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(message, &text, o);
  return text;
}

void AddAdminCommands(CLI::App& app, CommandRun* run) {
  const auto add = [&](const char* name, const char* help, int (*body)(const AdminFlags&), bool sim) {
    auto f = std::make_shared<AdminFlags>();
    CLI::App* cmd = app.add_subcommand(name, help);
    cmd->add_option("--server", f->server,
                    "embertd address (default $EMBERT_SERVER, else embertd's own default)")
        ->capture_default_str();
    if (sim) {
      cmd->add_option(
             "--sim", f->sim,
             "embert-sim address (default $EMBERT_SIM, else embert-sim's own default; \"\" skips it)")
          ->capture_default_str();
    }
    cmd->add_option("--json", f->json, "write JSON to this file (- for stdout) instead of the table");
    cmd->add_option("--connect-timeout-s", f->connect_timeout_s, "seconds to wait for each daemon")
        ->check(CLI::Range(1, 3600))
        ->capture_default_str();
    cmd->callback([run, f, body] { *run = [f, body] { return body(*f); }; });
  };
  add("health", "is each daemon serving (grpc.health.v1); exit 0 when all are", RunHealth, true);
  add("info", "the model, limits and policies embertd serves (GetModelInfo)", RunInfo, false);
  add("stats", "embertd's counters and latencies (GetStats)", RunStats, false);
}

}  // namespace embert::client
