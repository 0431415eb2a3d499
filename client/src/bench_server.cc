#include "embert/client/bench_server.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/random_panorama.h"
#include "embert/v1/agent.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace embert::client {
namespace {

double NearestRank(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0;
  size_t rank = static_cast<size_t>(std::ceil(q / 100.0 * static_cast<double>(sorted.size())));
  return sorted[std::clamp<size_t>(rank, 1, sorted.size()) - 1];
}

struct SessionRun {
  std::vector<double> latencies_ms;
  std::vector<double> overhead_ms;   // latency - model time
  std::vector<double> transport_ms;  // latency - server time
  int errors = 0;
  std::string first_error;
  absl::Time first = absl::InfiniteFuture();  // start of the first timed step
  absl::Time last = absl::InfinitePast();     // end of the last timed step
};

// one client thread with its own connection, as separate clients would have:
// open a session, step it, close it
void RunSession(const PanoramaShape& shape, const BenchServerOptions& o, int index,
                SessionRun* out) {
  ChannelOptions co;
  co.own_connection = true;
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(o.server, co);
  if (!channel.ok()) {
    out->errors += o.warmup + o.steps;
    out->first_error = std::string(channel.status().message());
    return;
  }
  std::unique_ptr<v1::Agent::Stub> owned = v1::Agent::NewStub(*channel);
  v1::Agent::Stub* stub = owned.get();
  std::mt19937_64 rng(o.seed * 1000003 + static_cast<uint64_t>(index));
  // a few panoramas per thread so that generating them stays out of the timed loop
  std::vector<v1::Panorama> panoramas;
  for (int i = 0; i < 4; ++i) panoramas.push_back(RandomPanorama(shape, rng, o.full));

  v1::CreateSessionRequest create;
  create.set_goal("Put a clean apple in the fridge.");
  create.add_instructions("Walk to the sink on the left.");
  create.add_instructions("Pick up the apple from the counter.");
  create.add_instructions("Wash the apple in the sink and put it in the fridge.");
  v1::CreateSessionResponse session;
  {
    grpc::ClientContext ctx;
    grpc::Status s = stub->CreateSession(&ctx, create, &session);
    if (!s.ok()) {
      out->errors += o.warmup + o.steps;
      out->first_error = s.error_message();
      return;
    }
  }
  v1::StepRequest step;
  step.set_session_id(session.session_id());
  v1::StepResponse response;
  for (int i = 0; i < o.warmup + o.steps; ++i) {
    *step.mutable_panorama() = panoramas[static_cast<size_t>(i) % panoramas.size()];
    if (i > 0) {
      step.mutable_last_action_result()->set_action(response.action());
      step.mutable_last_action_result()->set_success(true);
    }
    grpc::ClientContext ctx;
    absl::Time t0 = absl::Now();
    grpc::Status s = stub->Step(&ctx, step, &response);
    absl::Time t1 = absl::Now();
    if (!s.ok()) {
      if (out->errors++ == 0) out->first_error = s.error_message();
      continue;
    }
    if (i >= o.warmup) {
      double ms = absl::ToDoubleMilliseconds(t1 - t0);
      out->latencies_ms.push_back(ms);
      out->overhead_ms.push_back(ms - response.timing().model_ms());
      out->transport_ms.push_back(ms - response.timing().server_ms());
      out->first = std::min(out->first, t0);
      out->last = std::max(out->last, t1);
    }
  }
  if (o.keep_sessions) return;
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  v1::CloseSessionResponse closed;
  grpc::ClientContext ctx;
  if (!stub->CloseSession(&ctx, close, &closed).ok()) out->errors++;
}

}  // namespace

absl::StatusOr<BenchServerResult> RunServerBench(const BenchServerOptions& o) {
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(o.server);
  if (!channel.ok()) return channel.status();
  if (auto s = WaitConnected(*channel, o.server, absl::Seconds(o.connect_timeout_s)); !s.ok()) {
    return s;
  }
  std::unique_ptr<v1::Agent::Stub> stub = v1::Agent::NewStub(*channel);
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    if (auto s = FromGrpcStatus(stub->GetModelInfo(&ctx, {}, &info)); !s.ok()) return s;
  }
  PanoramaShape shape = ShapeFromModelInfo(info);

  std::vector<SessionRun> runs(static_cast<size_t>(o.sessions));
  std::vector<std::thread> threads;
  absl::Time t0 = absl::Now();
  for (int i = 0; i < o.sessions; ++i) {
    threads.emplace_back(RunSession, std::cref(shape), std::cref(o), i, &runs[i]);
  }
  for (std::thread& t : threads) t.join();
  double wall_s = absl::ToDoubleSeconds(absl::Now() - t0);

  BenchServerResult r;
  r.sessions = o.sessions;
  std::vector<double> all, overhead, transport;
  absl::Time first = absl::InfiniteFuture(), last = absl::InfinitePast();
  for (const SessionRun& run : runs) {
    all.insert(all.end(), run.latencies_ms.begin(), run.latencies_ms.end());
    overhead.insert(overhead.end(), run.overhead_ms.begin(), run.overhead_ms.end());
    transport.insert(transport.end(), run.transport_ms.begin(), run.transport_ms.end());
    r.errors += run.errors;
    if (r.first_error.empty()) r.first_error = run.first_error;
    first = std::min(first, run.first);
    last = std::max(last, run.last);
  }
  std::sort(all.begin(), all.end());
  std::sort(overhead.begin(), overhead.end());
  std::sort(transport.begin(), transport.end());
  r.overhead_p50_ms = NearestRank(overhead, 50);
  r.overhead_p95_ms = NearestRank(overhead, 95);
  r.transport_p50_ms = NearestRank(transport, 50);
  r.steps = static_cast<int>(all.size());
  r.wall_s = wall_s;
  // throughput over the window from the first timed step's start to the last one's end
  double window_s = r.steps > 0 ? absl::ToDoubleSeconds(last - first) : 0;
  r.steps_per_s = window_s > 0 ? static_cast<double>(r.steps) / window_s : 0;
  if (!all.empty()) {
    double sum = 0;
    for (double x : all) sum += x;
    r.mean_ms = sum / static_cast<double>(all.size());
    r.p50_ms = NearestRank(all, 50);
    r.p95_ms = NearestRank(all, 95);
    r.p99_ms = NearestRank(all, 99);
    r.max_ms = all.back();
  }
  v1::ServerStats stats;
  grpc::ClientContext ctx;
  if (stub->GetStats(&ctx, {}, &stats).ok()) {
    r.server_model_p50_ms = stats.model_latency().p50_ms();
    r.server_step_p50_ms = stats.step_latency().p50_ms();
    r.server_session_bytes = stats.session_bytes();
    uint64_t batches = 0, steps = 0;
    for (int k = 0; k < stats.batch_size_counts_size(); ++k) {
      batches += stats.batch_size_counts(k);
      steps += stats.batch_size_counts(k) * static_cast<uint64_t>(k + 1);
    }
    r.mean_batch = batches > 0 ? static_cast<double>(steps) / static_cast<double>(batches) : 0;
  }
  return r;
}

std::string BenchServerResultToJson(const BenchServerResult& r) {
  nlohmann::json j = {{"sessions", r.sessions},
                      {"steps", r.steps},
                      {"errors", r.errors},
                      {"wall_s", r.wall_s},
                      {"steps_per_s", r.steps_per_s},
                      {"mean_ms", r.mean_ms},
                      {"p50_ms", r.p50_ms},
                      {"p95_ms", r.p95_ms},
                      {"p99_ms", r.p99_ms},
                      {"max_ms", r.max_ms},
                      {"overhead_p50_ms", r.overhead_p50_ms},
                      {"overhead_p95_ms", r.overhead_p95_ms},
                      {"transport_p50_ms", r.transport_p50_ms},
                      {"server_model_p50_ms", r.server_model_p50_ms},
                      {"server_step_p50_ms", r.server_step_p50_ms},
                      {"mean_batch", r.mean_batch},
                      {"server_session_bytes", r.server_session_bytes}};
  return j.dump(2);
}

void AddBenchCommand(CLI::App& app, CommandRun* run) {
  CLI::App* bench = app.add_subcommand("bench", "benchmarks of the services");
  bench->require_subcommand(1);
  auto o = std::make_shared<BenchServerOptions>();
  o->server = DefaultServerAddress();
  auto json_path = std::make_shared<std::string>();
  CLI::App* server = bench->add_subcommand("server", "load generator for embertd");
  server
      ->add_option(
          "--server", o->server,
          "embertd address, unix:/path or host:port (default $EMBERT_SERVER, else embertd's own default)")
      ->capture_default_str();
  server->add_option("--sessions", o->sessions, "concurrent sessions")->check(CLI::Range(1, 4096));
  server->add_option("--steps", o->steps, "timed steps per session")->check(CLI::Range(1, 1000000));
  server->add_option("--warmup", o->warmup, "untimed steps per session first")
      ->check(CLI::Range(0, 1000));
  server->add_option("--seed", o->seed, "random seed of the panoramas");
  server->add_flag("--full", o->full, "fill every view with the most detections");
  server->add_flag("--keep-sessions", o->keep_sessions, "leave the sessions open at the end");
  server->add_option("--json", *json_path, "also write the result as JSON to this file");
  server->callback([run, o, json_path] {
    *run = [o, json_path] {
      absl::StatusOr<BenchServerResult> r = RunServerBench(*o);
      if (!r.ok()) {
        std::fprintf(stderr, "embert bench server: %s\n", std::string(r.status().message()).c_str());
        return 1;
      }
      std::printf("sessions %d  steps %d  errors %d  wall %.2f s\n", r->sessions, r->steps,
                  r->errors, r->wall_s);
      std::printf("steps/s %.2f\n", r->steps_per_s);
      std::printf("latency ms  mean %.2f  p50 %.2f  p95 %.2f  p99 %.2f  max %.2f\n", r->mean_ms,
                  r->p50_ms, r->p95_ms, r->p99_ms, r->max_ms);
      std::printf("server     model p50 %.2f ms  step p50 %.2f ms  mean batch %.2f  session bytes %llu\n",
                  r->server_model_p50_ms, r->server_step_p50_ms, r->mean_batch,
                  static_cast<unsigned long long>(r->server_session_bytes));
      std::printf("overhead   p50 %.3f ms  p95 %.3f ms (latency - model time, per step); transport p50 %.3f ms\n",
                  r->overhead_p50_ms, r->overhead_p95_ms, r->transport_p50_ms);
      if (r->errors > 0) std::printf("first error: %s\n", r->first_error.c_str());
      if (!json_path->empty()) {
        std::ofstream out(*json_path);
        out << BenchServerResultToJson(*r) << "\n";
        if (!out) {
          std::fprintf(stderr, "embert bench server: cannot write %s\n", json_path->c_str());
          return 1;
        }
      }
      return r->errors == 0 ? 0 : 3;
    };
  });
}

}  // namespace embert::client
