#include "embert/client/bench_server.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <latch>
#include <memory>
#include <optional>
#include <semaphore>
#include <sstream>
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

// VmRSS of `pid` in kB, from /proc/PID/status
absl::StatusOr<uint64_t> ReadRssKb(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) != 0) continue;
    std::istringstream fields(line.substr(6));
    uint64_t kb = 0;
    if (fields >> kb) return kb;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--rss-pid ", pid, ": no VmRSS in /proc/", pid, "/status (no such process?)"));
}

// what one session thread saw
struct SessionRun {
  std::vector<double> latencies_ms;
  std::vector<double> overhead_ms;   // latency - model time
  std::vector<double> transport_ms;  // latency - server time
  std::map<std::string, int> errors_by_code;
  std::string first_error;
  bool refused = false;                       // never opened
  absl::Time first = absl::InfiniteFuture();  // start of the first timed step
  absl::Time last = absl::InfinitePast();     // end of the last timed step
  int issued = 0, late = 0;                   // open loop
  absl::Time first_issue = absl::InfiniteFuture(), last_issue = absl::InfinitePast();

  void Fail(absl::StatusCode code, absl::string_view message) {
    if (errors_by_code.empty()) first_error = std::string(message);
    errors_by_code[absl::StatusCodeToString(code)]++;
  }
  void Fail(const grpc::Status& s) { Fail(static_cast<absl::StatusCode>(s.error_code()), s.error_message()); }
};

// what the session threads of one run share
struct RunPlan {
  RunPlan(const BenchServerOptions& options, const PanoramaShape& panorama_shape)
      : o(options),
        shape(panorama_shape),
        open_loop(options.rate > 0),
        ready(open_loop ? options.sessions + 1 : 0),
        go(open_loop ? 1 : 0),
        stepped(options.sessions),
        may_close(1) {
    if (o.concurrency > 0) in_flight.emplace(o.concurrency);
    if (open_loop) {
      total_slots =
          o.duration_s > 0 ? std::llround(o.rate * o.duration_s) : static_cast<int64_t>(o.sessions) * o.steps;
      planned = total_slots;
    } else {
      planned = o.duration_s > 0 ? 0 : static_cast<int64_t>(o.sessions) * o.steps;
    }
  }

  const BenchServerOptions& o;
  const PanoramaShape& shape;
  const bool open_loop;
  std::optional<std::counting_semaphore<>> in_flight;  // Step calls in flight, if limited
  std::latch ready;           // open loop: every session open and warmed up, and the main thread
  std::latch go;              // open loop: the schedule's start is set
  std::latch stepped;         // every session is done stepping (or never opened)
  std::latch may_close;       // the main thread took the last in-run RSS sample
  absl::Time start;           // the threads' start
  absl::Time schedule_start;  // open loop: slot k is due at schedule_start + k / rate
  int64_t total_slots = 0;    // open loop: timed calls to issue
  std::atomic<int64_t> next_slot{0};
  std::atomic<int64_t> planned{0};  // timed steps expected, for the RSS quarters (steps mode)
  std::atomic<int64_t> done{0};     // timed steps attempted
};

// one session's connection, request and last answer
class SessionClient {
 public:
  SessionClient(RunPlan* plan, int index, SessionRun* out) : plan_(*plan), out_(*out) {
    std::mt19937_64 rng(plan_.o.seed * 1000003 + static_cast<uint64_t>(index));
    // a few panoramas per thread so that generating them stays out of the timed loop
    for (int i = 0; i < 4; ++i) panoramas_.push_back(RandomPanorama(plan_.shape, rng, plan_.o.full));
  }

  // connects and creates the session; false (counted) when either fails
  bool Open() {
    ChannelOptions co;
    co.own_connection = true;
    absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(plan_.o.server, co);
    if (!channel.ok()) {
      out_.Fail(channel.status().code(), channel.status().message());
      return false;
    }
    // many sessions connecting at once can take longer than one connection attempt
    if (absl::Status s = WaitConnected(*channel, plan_.o.server, absl::Seconds(plan_.o.connect_timeout_s));
        !s.ok()) {
      out_.Fail(s.code(), s.message());
      return false;
    }
    stub_ = v1::Agent::NewStub(*channel);
    v1::CreateSessionRequest create;
    create.set_goal("Put a clean apple in the fridge.");
    create.add_instructions("Walk to the sink on the left.");
    create.add_instructions("Pick up the apple from the counter.");
    create.add_instructions("Wash the apple in the sink and put it in the fridge.");
    v1::CreateSessionResponse session;
    grpc::ClientContext ctx;
    ProposeSessionId(&ctx, create.mutable_session_id());  // a balancer in front places it where its steps go
    grpc::Status s = stub_->CreateSession(&ctx, create, &session);
    if (!s.ok()) {
      out_.Fail(s);
      return false;
    }
    step_.set_session_id(session.session_id());
    return true;
  }

  // one Step call, holding a concurrency permit if there is a limit; `due` is
  // when the call should have started (now in closed loop), the timed latency
  // counts from it
  void Step(bool timed, std::optional<absl::Time> due = std::nullopt) {
    *step_.mutable_panorama() = panoramas_[static_cast<size_t>(index_) % panoramas_.size()];
    if (index_ > 0) {
      step_.mutable_last_action_result()->set_action(response_.action());
      step_.mutable_last_action_result()->set_success(true);
    }
    ++index_;
    if (plan_.in_flight) plan_.in_flight->acquire();
    grpc::ClientContext ctx;
    SetSessionKey(&ctx, step_.session_id());
    absl::Time t0 = absl::Now();
    grpc::Status s = stub_->Step(&ctx, step_, &response_);
    absl::Time t1 = absl::Now();
    if (plan_.in_flight) plan_.in_flight->release();
    if (due) {
      out_.issued++;
      if (absl::ToDoubleMilliseconds(t0 - *due) > kLateMs) out_.late++;
      out_.first_issue = std::min(out_.first_issue, t0);
      out_.last_issue = std::max(out_.last_issue, t0);
    }
    if (timed) plan_.done.fetch_add(1, std::memory_order_relaxed);
    if (!s.ok()) {
      out_.Fail(s);
      return;
    }
    if (!timed) return;
    double ms = absl::ToDoubleMilliseconds(t1 - due.value_or(t0));
    out_.latencies_ms.push_back(ms);
    out_.overhead_ms.push_back(ms - response_.timing().model_ms());
    out_.transport_ms.push_back(ms - response_.timing().server_ms());
    out_.first = std::min(out_.first, t0);
    out_.last = std::max(out_.last, t1);
  }

  void Close() {
    v1::CloseSessionRequest close;
    close.set_session_id(step_.session_id());
    v1::CloseSessionResponse closed;
    grpc::ClientContext ctx;
    SetSessionKey(&ctx, close.session_id());
    grpc::Status s = stub_->CloseSession(&ctx, close, &closed);
    if (!s.ok()) out_.Fail(s);
  }

 private:
  RunPlan& plan_;
  SessionRun& out_;
  std::vector<v1::Panorama> panoramas_;
  std::unique_ptr<v1::Agent::Stub> stub_;
  v1::StepRequest step_;
  v1::StepResponse response_;
  int index_ = 0;  // steps sent so far
};

// takes the next due slot until all are taken
void StepOpenLoop(RunPlan& plan, SessionClient& client) {
  for (;;) {
    int64_t k = plan.next_slot.fetch_add(1);
    if (k >= plan.total_slots) return;
    absl::Time due = plan.schedule_start + absl::Seconds(static_cast<double>(k) / plan.o.rate);
    absl::SleepFor(due - absl::Now());  // no-op when already due
    client.Step(true, due);
  }
}

// one client thread with its own connection, as separate clients would have:
// open a session, step it, close it once every session is done stepping
void RunSession(RunPlan* plan, int index, SessionRun* out) {
  const BenchServerOptions& o = plan->o;
  SessionClient client(plan, index, out);
  if (!client.Open()) {
    out->refused = true;
    if (!plan->open_loop && o.duration_s <= 0) plan->planned.fetch_sub(o.steps);
    if (plan->open_loop) plan->ready.count_down();
    plan->stepped.count_down();
    return;
  }
  for (int i = 0; i < o.warmup; ++i) client.Step(false);
  if (plan->open_loop) {
    plan->ready.arrive_and_wait();
    plan->go.wait();
    StepOpenLoop(*plan, client);
  } else if (o.duration_s > 0) {
    absl::Time deadline = plan->start + absl::Seconds(o.duration_s);
    while (absl::Now() < deadline) client.Step(true);
  } else {
    for (int i = 0; i < o.steps; ++i) client.Step(true);
  }
  plan->stepped.count_down();
  plan->may_close.wait();
  if (!o.keep_sessions) client.Close();
}

// fraction of the timed steps behind us, for the RSS quarters
double Progress(const RunPlan& plan) {
  const BenchServerOptions& o = plan.o;
  if (o.duration_s > 0) {
    absl::Time from = plan.open_loop ? plan.schedule_start : plan.start;
    return absl::ToDoubleSeconds(absl::Now() - from) / o.duration_s;
  }
  int64_t planned = plan.planned.load();
  return planned > 0 ? static_cast<double>(plan.done.load()) / static_cast<double>(planned) : 1;
}

// waits for the sessions to finish stepping, sampling RSS at q1..q3 on the way
void WatchRun(RunPlan& plan, std::vector<RssSample>* rss) {
  if (plan.o.rss_pid <= 0) {
    plan.stepped.wait();
    return;
  }
  int quarter = 1;
  while (!plan.stepped.try_wait()) {
    if (quarter <= 3 && Progress(plan) >= quarter / 4.0) {
      if (auto kb = ReadRssKb(plan.o.rss_pid); kb.ok()) {
        rss->push_back({absl::StrCat("q", quarter), *kb});
      }
      ++quarter;
      continue;
    }
    absl::SleepFor(absl::Milliseconds(5));
  }
  // a run shorter than the polling: the quarters it passed unseen, now
  for (; quarter <= 3; ++quarter) {
    if (auto kb = ReadRssKb(plan.o.rss_pid); kb.ok()) {
      rss->push_back({absl::StrCat("q", quarter), *kb});
    }
  }
}

void SampleRss(pid_t pid, const char* at, std::vector<RssSample>* rss) {
  if (pid <= 0) return;
  if (auto kb = ReadRssKb(pid); kb.ok()) rss->push_back({at, *kb});
}

// "cold" before any session, then "start" after one session has stepped and
// closed (and kRssSettle): its steps fault in the code and build the buffers
// every later step reuses, which is not growth. An error if that session fails.
absl::Status SampleBaseline(const BenchServerOptions& o, const PanoramaShape& shape,
                            std::vector<RssSample>* rss) {
  SampleRss(o.rss_pid, "cold", rss);
  RunPlan plan(o, shape);
  SessionRun run;
  SessionClient client(&plan, /*index=*/-1, &run);
  if (client.Open()) {
    for (int i = 0; i < 2; ++i) client.Step(false);  // the first also runs the language pass
    client.Close();
  }
  if (!run.errors_by_code.empty()) {
    return absl::UnavailableError(
        absl::StrCat("the session before the start sample failed: ", run.first_error));
  }
  absl::SleepFor(kRssSettle);
  SampleRss(o.rss_pid, "start", rss);
  return absl::OkStatus();
}

void Summarize(const std::vector<SessionRun>& runs, BenchServerResult* r) {
  std::vector<double> all, overhead, transport;
  absl::Time first = absl::InfiniteFuture(), last = absl::InfinitePast();
  absl::Time first_issue = absl::InfiniteFuture(), last_issue = absl::InfinitePast();
  for (const SessionRun& run : runs) {
    all.insert(all.end(), run.latencies_ms.begin(), run.latencies_ms.end());
    overhead.insert(overhead.end(), run.overhead_ms.begin(), run.overhead_ms.end());
    transport.insert(transport.end(), run.transport_ms.begin(), run.transport_ms.end());
    for (const auto& [code, n] : run.errors_by_code) {
      r->errors_by_code[code] += n;
      r->errors += n;
    }
    if (r->first_error.empty()) r->first_error = run.first_error;
    r->refused_sessions += run.refused ? 1 : 0;
    first = std::min(first, run.first);
    last = std::max(last, run.last);
    r->issued += run.issued;
    r->late += run.late;
    first_issue = std::min(first_issue, run.first_issue);
    last_issue = std::max(last_issue, run.last_issue);
  }
  std::sort(all.begin(), all.end());
  std::sort(overhead.begin(), overhead.end());
  std::sort(transport.begin(), transport.end());
  r->overhead_p50_ms = NearestRank(overhead, 50);
  r->overhead_p95_ms = NearestRank(overhead, 95);
  r->transport_p50_ms = NearestRank(transport, 50);
  r->steps = static_cast<int>(all.size());
  // throughput over the window from the first timed step's start to the last one's end
  double window_s = r->steps > 0 ? absl::ToDoubleSeconds(last - first) : 0;
  r->steps_per_s = window_s > 0 ? static_cast<double>(r->steps) / window_s : 0;
  // n calls issued on time span n - 1 intervals
  double issue_s = r->issued > 1 ? absl::ToDoubleSeconds(last_issue - first_issue) : 0;
  r->achieved_rate = issue_s > 0 ? static_cast<double>(r->issued - 1) / issue_s : 0;
  if (!all.empty()) {
    double sum = 0;
    for (double x : all) sum += x;
    r->mean_ms = sum / static_cast<double>(all.size());
    r->p50_ms = NearestRank(all, 50);
    r->p95_ms = NearestRank(all, 95);
    r->p99_ms = NearestRank(all, 99);
    r->max_ms = all.back();
  }
}

void AddServerStats(v1::Agent::Stub& stub, BenchServerResult* r) {
  v1::ServerStats stats;
  grpc::ClientContext ctx;
  if (!stub.GetStats(&ctx, {}, &stats).ok()) return;
  r->server_model_p50_ms = stats.model_latency().p50_ms();
  r->server_step_p50_ms = stats.step_latency().p50_ms();
  r->server_session_bytes = stats.session_bytes();
  uint64_t batches = 0, steps = 0;
  for (int k = 0; k < stats.batch_size_counts_size(); ++k) {
    batches += stats.batch_size_counts(k);
    steps += stats.batch_size_counts(k) * static_cast<uint64_t>(k + 1);
  }
  r->mean_batch = batches > 0 ? static_cast<double>(steps) / static_cast<double>(batches) : 0;
}

}  // namespace

absl::Status BenchServerOptions::Validate() const {
  if (sessions < 1 || sessions > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("--sessions ", sessions, ": must be in [1, 4096]"));
  }
  if (duration_s < 0 || !std::isfinite(duration_s)) {
    return absl::InvalidArgumentError(absl::StrCat("--duration ", duration_s, ": must be > 0"));
  }
  if (duration_s == 0 && steps < 1) {
    return absl::InvalidArgumentError(absl::StrCat("--steps ", steps, ": must be >= 1"));
  }
  if (rate < 0 || !std::isfinite(rate)) {
    return absl::InvalidArgumentError(absl::StrCat("--rate ", rate, ": must be > 0"));
  }
  if (rate > 0 && duration_s > 0 && std::llround(rate * duration_s) < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rate ", rate, " x --duration ", duration_s, ": less than one call"));
  }
  if (concurrency < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--concurrency ", concurrency, ": must be >= 1"));
  }
  if (warmup < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--warmup ", warmup, ": must be >= 0"));
  }
  return absl::OkStatus();
}

absl::StatusOr<BenchServerResult> RunServerBench(const BenchServerOptions& o) {
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  BenchServerResult r;
  if (o.rss_pid > 0) {
    absl::StatusOr<uint64_t> kb = ReadRssKb(o.rss_pid);
    if (!kb.ok()) return kb.status();
  }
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

  if (o.rss_pid > 0) {
    if (absl::Status s = SampleBaseline(o, shape, &r.rss); !s.ok()) return s;
  }
  RunPlan plan(o, shape);
  std::vector<SessionRun> runs(static_cast<size_t>(o.sessions));
  std::vector<std::thread> threads;
  absl::Time t0 = absl::Now();
  plan.start = t0;
  threads.reserve(static_cast<size_t>(o.sessions));
  for (int i = 0; i < o.sessions; ++i) threads.emplace_back(RunSession, &plan, i, &runs[i]);
  if (plan.open_loop) {
    plan.ready.arrive_and_wait();
    plan.schedule_start = absl::Now();
    plan.go.count_down();
  }
  WatchRun(plan, &r.rss);
  SampleRss(o.rss_pid, "q4", &r.rss);
  plan.may_close.count_down();
  for (std::thread& t : threads) t.join();
  r.wall_s = absl::ToDoubleSeconds(absl::Now() - t0);
  if (o.rss_pid > 0) absl::SleepFor(kRssSettle);
  SampleRss(o.rss_pid, "closed", &r.rss);

  r.sessions = o.sessions;
  Summarize(runs, &r);
  AddServerStats(*stub, &r);
  return r;
}

std::string BenchServerResultToJson(const BenchServerResult& r) {
  nlohmann::json j = {{"sessions", r.sessions},
                      {"refused_sessions", r.refused_sessions},
                      {"steps", r.steps},
                      {"errors", r.errors},
                      {"errors_by_code", r.errors_by_code},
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
  if (r.issued > 0) {
    j["issued"] = r.issued;
    j["achieved_rate"] = r.achieved_rate;
    j["late"] = r.late;
  }
  if (!r.rss.empty()) {
    nlohmann::json rss = nlohmann::json::object();
    for (const RssSample& s : r.rss) rss[s.at] = s.rss_kb;
    j["rss_kb"] = rss;
  }
  return j.dump(2);
}

namespace {

// RSS at label `at`, 0 if not sampled
uint64_t RssAt(const BenchServerResult& r, std::string_view at) {
  for (const RssSample& s : r.rss) {
    if (s.at == at) return s.rss_kb;
  }
  return 0;
}

double PercentChange(uint64_t from, uint64_t to) {
  return from > 0 ? 100.0 * (static_cast<double>(to) - static_cast<double>(from)) / static_cast<double>(from)
                  : 0;
}

void PrintResult(const BenchServerOptions& o, const BenchServerResult& r) {
  std::printf("sessions %d  steps %d  errors %d  wall %.2f s\n", r.sessions, r.steps, r.errors, r.wall_s);
  std::printf("steps/s %.2f\n", r.steps_per_s);
  std::printf("latency ms  mean %.2f  p50 %.2f  p95 %.2f  p99 %.2f  max %.2f\n", r.mean_ms, r.p50_ms,
              r.p95_ms, r.p99_ms, r.max_ms);
  std::printf("server     model p50 %.2f ms  step p50 %.2f ms  mean batch %.2f  session bytes %llu\n",
              r.server_model_p50_ms, r.server_step_p50_ms, r.mean_batch,
              static_cast<unsigned long long>(r.server_session_bytes));
  std::printf("overhead   p50 %.3f ms  p95 %.3f ms (latency - model time, per step); transport p50 %.3f ms\n",
              r.overhead_p50_ms, r.overhead_p95_ms, r.transport_p50_ms);
  if (o.rate > 0) {
    std::printf("open loop  issued %d  rate %.2f/s (asked %.2f/s)  late %d (started > %.0f ms after due)\n",
                r.issued, r.achieved_rate, o.rate, r.late, kLateMs);
  }
  if (!r.rss.empty()) {
    std::printf("server RSS kB ");
    for (const RssSample& s : r.rss) {
      std::printf(" %s %llu", s.at.c_str(), static_cast<unsigned long long>(s.rss_kb));
    }
    std::printf("  (q2->q4 %+.1f%%, closed vs start %+.1f%%)\n",
                PercentChange(RssAt(r, "q2"), RssAt(r, "q4")),
                PercentChange(RssAt(r, "start"), RssAt(r, "closed")));
  }
  if (r.errors > 0) {
    std::printf("errors by code ");
    for (const auto& [code, n] : r.errors_by_code) std::printf(" %s: %d", code.c_str(), n);
    std::printf("  (refused sessions %d)\n", r.refused_sessions);
    std::printf("first error: %s\n", r.first_error.c_str());
  }
}

}  // namespace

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
  server->add_option("--sessions", o->sessions, "sessions, one connection each")->check(CLI::Range(1, 4096));
  CLI::Option* steps = server->add_option("--steps", o->steps, "timed steps per session (default 20)")
                           ->check(CLI::Range(1, 1000000));
  server
      ->add_option("--duration", o->duration_s,
                   "seconds of timed steps instead of a step count (excludes --steps)")
      ->check(CLI::Range(0.001, 7.0 * 24 * 3600))
      ->excludes(steps);
  server
      ->add_option("--rate", o->rate,
                   "open loop: timed steps per second in total, on a schedule regardless of answers")
      ->check(CLI::Range(0.001, 1e6));
  server->add_option("--concurrency", o->concurrency, "most Step calls in flight at once")
      ->check(CLI::Range(1, 4096));
  server->add_option("--warmup", o->warmup, "untimed steps per session first")->check(CLI::Range(0, 1000));
  server->add_option("--seed", o->seed, "random seed of the panoramas");
  server->add_flag("--full", o->full, "fill every view with the most detections");
  server->add_flag("--keep-sessions", o->keep_sessions, "leave the sessions open at the end");
  server
      ->add_option("--rss-pid", o->rss_pid,
                   "sample this process's resident memory (embertd's, on this machine) before any "
                   "session, after one warm-up session (the start), at each quarter and after the "
                   "sessions close")
      ->check(CLI::PositiveNumber);
  server->add_option("--json", *json_path, "also write the result as JSON to this file");
  server->callback([run, o, json_path] {
    *run = [o, json_path] {
      absl::StatusOr<BenchServerResult> r = RunServerBench(*o);
      if (!r.ok()) {
        std::fprintf(stderr, "embert bench server: %s\n", std::string(r.status().message()).c_str());
        return 1;
      }
      PrintResult(*o, *r);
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
