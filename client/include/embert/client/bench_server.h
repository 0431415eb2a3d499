// `embert bench server`: drives embertd with N sessions on random but valid
// panoramas and reports throughput, latency, failed calls by gRPC code and,
// for soaks, the server's resident memory over the run.
//
// Closed loop (the default): each session steps as soon as its last answer came
// back, `steps` times or for `duration_s`. Open loop (`rate` > 0): calls are
// due on a fixed schedule of `rate` per second in total, whatever the answers;
// a free session takes the next due call, so a slow server makes calls late
// and their latency, counted from the due time, includes the wait.
#ifndef EMBERT_CLIENT_BENCH_SERVER_H_
#define EMBERT_CLIENT_BENCH_SERVER_H_

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace embert::client {

struct BenchServerOptions {
  std::string server;     // unix:/path or host:port
  int sessions = 8;       // sessions, one client thread and connection each
  int steps = 20;         // timed steps per session; ignored when duration_s > 0
  double duration_s = 0;  // > 0: run the timed steps for this long instead of `steps`
  double rate = 0;        // > 0: open loop, this many timed steps per second in total
  int concurrency = 0;    // > 0: at most this many Step calls in flight; sessions take turns
  int warmup = 1;         // untimed steps per session first (the language pass runs on step 0)
  uint64_t seed = 1;
  bool full = false;           // every view full of detections instead of a random count
  bool keep_sessions = false;  // leave the sessions open (capacity measurements)
  pid_t rss_pid = 0;           // > 0: sample this process's VmRSS (the server's, on this machine)
  int connect_timeout_s = 10;

  // InvalidArgument naming the field and the value when one is out of range.
  absl::Status Validate() const;
};

// The server's resident memory at one point of the run.
struct RssSample {
  std::string at;  // "cold" (before any session), "start" (kRssSettle after one
                   // session of two steps closed: the first steps fault in code and
                   // build buffers that later steps reuse), "q1".."q4" (quarters of
                   // the timed steps; q4 with every session still open), "closed"
                   // (kRssSettle after the last session closed)
  uint64_t rss_kb = 0;
};

struct BenchServerResult {
  int sessions = 0;
  int refused_sessions = 0;  // CreateSession failed (e.g. RESOURCE_EXHAUSTED at max_sessions)
  int steps = 0;             // timed steps that succeeded
  int errors = 0;            // failed calls of any kind (CreateSession, Step, CloseSession)
  std::map<std::string, int> errors_by_code;  // gRPC code name ("RESOURCE_EXHAUSTED") -> calls
  std::string first_error;
  double wall_s = 0;
  double steps_per_s = 0;
  double mean_ms = 0, p50_ms = 0, p95_ms = 0, p99_ms = 0, max_ms = 0;  // client-seen Step latency
  // per step, client-seen latency minus the server's model time for that step
  double overhead_p50_ms = 0, overhead_p95_ms = 0;
  // per step, client-seen latency minus the server's own time (transport + client)
  double transport_p50_ms = 0;
  // open loop only: timed calls issued, the rate they were issued at, and how many
  // started more than kLateMs after they were due
  int issued = 0;
  double achieved_rate = 0;
  int late = 0;
  // from GetStats after the run (the server's windows include earlier calls)
  double server_model_p50_ms = 0;     // time inside Model::Step/StepBatch per batch
  double server_step_p50_ms = 0;      // arrival to response inside the server
  double mean_batch = 0;              // network steps per model call
  uint64_t server_session_bytes = 0;  // memory the server's open sessions hold after the run
  std::vector<RssSample> rss;         // empty unless rss_pid was given
};

// How long after the sessions close the "closed" RSS sample waits, so that the
// server's periodic work (embertd's 250 ms reaper returns freed memory) has run.
inline constexpr absl::Duration kRssSettle = absl::Seconds(1);

// An open-loop call that starts later than this after its due time is late.
inline constexpr double kLateMs = 1.0;

// Runs the benchmark; an error when the options are invalid, the RSS process
// cannot be read, or the server cannot be reached or described (failed calls
// during the run are counted in `errors` and `errors_by_code`).
absl::StatusOr<BenchServerResult> RunServerBench(const BenchServerOptions& options);

// {"sessions", "steps", "errors", "errors_by_code", "steps_per_s", "p50_ms", ...,
//  "rss_kb": {"start", "q1", ...}} (open-loop fields only in open loop)
std::string BenchServerResultToJson(const BenchServerResult& result);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_BENCH_SERVER_H_
