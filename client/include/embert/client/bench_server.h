// `embert bench server`: drives embertd with N concurrent sessions of M steps
// each, on random but valid panoramas, and reports throughput and latency.
#ifndef EMBERT_CLIENT_BENCH_SERVER_H_
#define EMBERT_CLIENT_BENCH_SERVER_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"

namespace embert::client {

struct BenchServerOptions {
  std::string server;  // unix:/path or host:port
  int sessions = 8;    // concurrent sessions, one client thread each
  int steps = 20;      // timed steps per session
  int warmup = 1;      // untimed steps per session first (the language pass runs on step 0)
  uint64_t seed = 1;
  bool full = false;   // every view full of detections instead of a random count
  bool keep_sessions = false;  // leave the sessions open (capacity measurements)
  int connect_timeout_s = 10;
};

struct BenchServerResult {
  int sessions = 0;
  int steps = 0;   // timed steps that succeeded
  int errors = 0;  // failed RPCs of any kind
  std::string first_error;
  double wall_s = 0;
  double steps_per_s = 0;
  double mean_ms = 0, p50_ms = 0, p95_ms = 0, p99_ms = 0, max_ms = 0;  // client-seen Step latency
  // per step, client-seen latency minus the server's model time for that step
  double overhead_p50_ms = 0, overhead_p95_ms = 0;
  // per step, client-seen latency minus the server's own time (transport + client)
  double transport_p50_ms = 0;
  // from GetStats after the run (the server's windows include earlier calls)
  double server_model_p50_ms = 0;  // time inside Model::Step/StepBatch per batch
  double server_step_p50_ms = 0;   // arrival to response inside the server
  double mean_batch = 0;           // network steps per model call
  uint64_t server_session_bytes = 0;  // memory the server's open sessions hold after the run
};

// Runs the benchmark; an error only when the server cannot be reached or
// described (failed steps are counted in `errors`).
absl::StatusOr<BenchServerResult> RunServerBench(const BenchServerOptions& options);

// {"sessions", "steps", "errors", "steps_per_s", "p50_ms", "p95_ms", "p99_ms", ...}
std::string BenchServerResultToJson(const BenchServerResult& result);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_BENCH_SERVER_H_
