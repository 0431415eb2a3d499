// `embert session create|step|get|close`: drives embertd by hand. Requests
// are read from JSON files and responses printed as JSON, both in protobuf's
// canonical JSON mapping of agent.proto (field names in lowerCamelCase, e.g.
// {"goal": "...", "instructions": ["..."]} for create).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/episode_runner.h"
#include "embert/rpc/server_support.h"
#include "embert/v1/agent.grpc.pb.h"

namespace embert::client {
namespace {

struct SessionFlags {
  std::string server = DefaultServerAddress();
  std::string request;  // JSON file; "-" reads stdin
  std::string session;  // id, or fills request.session_id
  std::string out;      // write the response here too
  int connect_timeout_s = 10;
};

absl::StatusOr<std::string> ReadRequestText(const std::string& path) {
  std::stringstream ss;
  if (path == "-") {
    ss << std::cin.rdbuf();
  } else {
    std::ifstream in(path);
    if (!in) return absl::NotFoundError(absl::StrCat("cannot read --request ", path));
    ss << in.rdbuf();
  }
  return ss.str();
}

template <typename M>
absl::Status ParseJson(const std::string& text, const std::string& path, M* msg) {
  auto s = google::protobuf::util::JsonStringToMessage(text, msg);
  if (!s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, " is not a valid ", msg->GetTypeName(), ": ", s.ToString()));
  }
  return absl::OkStatus();
}

template <typename M>
int PrintJson(const M& msg, const SessionFlags& f) {
  const std::string text = ProtoJson(msg);
  std::fputs(text.c_str(), stdout);
  if (!f.out.empty()) {
    std::ofstream out(f.out);
    out << text;
    if (!out) {
      std::fprintf(stderr, "embert session: cannot write %s\n", f.out.c_str());
      return 1;
    }
  }
  return 0;
}

int Fail(const std::string& what, const absl::Status& s) {
  std::fprintf(stderr, "embert session %s: %s\n", what.c_str(), std::string(s.message()).c_str());
  return s.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

// one unary call: connect, call, print
template <typename Req, typename Resp, typename Call>
int Unary(const std::string& what, const SessionFlags& f, Req& req, Call call) {
  auto channel = ConnectService("embertd", f.server, f.connect_timeout_s);
  if (!channel.ok()) return Fail(what, channel.status());
  auto stub = v1::Agent::NewStub(*channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(60)));
  SetSessionKey(&ctx, req.session_id());
  Resp resp;
  grpc::Status s = call(stub.get(), &ctx, req, &resp);
  if (!s.ok()) return Fail(what, absl::Status(FromGrpcStatus(s).code(), "embertd: " + s.error_message()));
  return PrintJson(resp, f);
}

template <typename Req>
absl::Status LoadRequest(const SessionFlags& f, Req* req) {
  if (f.request.empty()) return absl::OkStatus();
  auto text = ReadRequestText(f.request);
  if (!text.ok()) return text.status();
  return ParseJson(*text, f.request, req);
}

void AddCommon(CLI::App* cmd, SessionFlags* f, bool request, bool session) {
  cmd->add_option("--server", f->server,
                  "embertd address (default $EMBERT_SERVER, else embertd's own default)")
      ->capture_default_str();
  if (request) cmd->add_option("--request", f->request, "request JSON file ('-' for stdin)");
  if (session) cmd->add_option("--session", f->session, "session id (overrides the file's)");
  cmd->add_option("--out", f->out, "also write the response JSON to this file");
  cmd->add_option("--connect-timeout-s", f->connect_timeout_s, "seconds to wait for embertd");
}

}  // namespace

void AddSessionCommand(CLI::App& app, CommandRun* run) {
  CLI::App* session = app.add_subcommand(
      "session", "drive embertd by hand: requests and responses as JSON (agent.proto mapping)");
  session->require_subcommand(1);

  auto fc = std::make_shared<SessionFlags>();
  CLI::App* create = session->add_subcommand("create", "CreateSession from a JSON request");
  AddCommon(create, fc.get(), true, false);
  create->callback([run, fc] {
    *run = [fc] {
      v1::CreateSessionRequest req;
      if (fc->request.empty()) return Fail("create", absl::InvalidArgumentError("--request is required"));
      if (absl::Status s = LoadRequest(*fc, &req); !s.ok()) return Fail("create", s);
      // the client names the session, so that a balancer places it where its later calls go
      if (req.session_id().empty()) req.set_session_id(rpc::NewRandomId());
      return Unary<v1::CreateSessionRequest, v1::CreateSessionResponse>(
          "create", *fc, req, [](v1::Agent::Stub* st, grpc::ClientContext* c, auto& r, auto* o) {
            return st->CreateSession(c, r, o);
          });
    };
  });

  auto fs = std::make_shared<SessionFlags>();
  CLI::App* step = session->add_subcommand("step", "Step from a JSON request (panorama, last_action_result)");
  AddCommon(step, fs.get(), true, true);
  step->callback([run, fs] {
    *run = [fs] {
      v1::StepRequest req;
      if (fs->request.empty()) return Fail("step", absl::InvalidArgumentError("--request is required"));
      if (absl::Status s = LoadRequest(*fs, &req); !s.ok()) return Fail("step", s);
      if (!fs->session.empty()) req.set_session_id(fs->session);
      return Unary<v1::StepRequest, v1::StepResponse>(
          "step", *fs, req,
          [](v1::Agent::Stub* st, grpc::ClientContext* c, auto& r, auto* o) { return st->Step(c, r, o); });
    };
  });

  auto fg = std::make_shared<SessionFlags>();
  CLI::App* get = session->add_subcommand("get", "GetSession");
  AddCommon(get, fg.get(), false, true);
  get->callback([run, fg] {
    *run = [fg] {
      v1::GetSessionRequest req;
      if (fg->session.empty()) return Fail("get", absl::InvalidArgumentError("--session is required"));
      req.set_session_id(fg->session);
      return Unary<v1::GetSessionRequest, v1::SessionInfo>(
          "get", *fg, req, [](v1::Agent::Stub* st, grpc::ClientContext* c, auto& r, auto* o) {
            return st->GetSession(c, r, o);
          });
    };
  });

  auto fx = std::make_shared<SessionFlags>();
  CLI::App* close = session->add_subcommand("close", "CloseSession");
  AddCommon(close, fx.get(), false, true);
  close->callback([run, fx] {
    *run = [fx] {
      v1::CloseSessionRequest req;
      if (fx->session.empty()) return Fail("close", absl::InvalidArgumentError("--session is required"));
      req.set_session_id(fx->session);
      return Unary<v1::CloseSessionRequest, v1::CloseSessionResponse>(
          "close", *fx, req, [](v1::Agent::Stub* st, grpc::ClientContext* c, auto& r, auto* o) {
            return st->CloseSession(c, r, o);
          });
    };
  });
}

}  // namespace embert::client
