#include "embert/datagen/shard_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"

namespace embert::datagen {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Duration(double s) {
  if (s < 0 || s > 1e7) return "?";
  const long t = std::lround(s);
  return t >= 3600 ? absl::StrFormat("%ldh%02ldm", t / 3600, t / 60 % 60)
                   : absl::StrFormat("%ldm%02lds", t / 60, t % 60);
}

// what the threads share
struct Run {
  const ShardRunOptions* options = nullptr;
  int shard_size = 0, selected = 0;
  std::vector<int> pending;  // shard indices to make
  fs::path dir;
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::chrono::steady_clock::time_point start;

  absl::Mutex mu;
  Manifest* manifest ABSL_GUARDED_BY(mu) = nullptr;
  absl::Status error ABSL_GUARDED_BY(mu);
  int shards_done ABSL_GUARDED_BY(mu) = 0;
  long trajectories ABSL_GUARDED_BY(mu) = 0, kept ABSL_GUARDED_BY(mu) = 0, dropped ABSL_GUARDED_BY(mu) = 0;
  long steps ABSL_GUARDED_BY(mu) = 0, detections ABSL_GUARDED_BY(mu) = 0, bytes ABSL_GUARDED_BY(mu) = 0;
  long queued ABSL_GUARDED_BY(mu) = 0;  // trajectories in the pending shards
  double last_print ABSL_GUARDED_BY(mu) = -1;

  double Elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  void Fail(absl::Status s) {
    absl::MutexLock l(&mu);
    if (error.ok()) error = std::move(s);
    failed = true;
  }
  void Progress(bool force) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    if (options->quiet) return;
    const double t = Elapsed();
    if (!force && t - last_print < 1.0) return;
    last_print = t;
    const double rate = t > 0 ? static_cast<double>(trajectories) / t : 0;
    const double eta = rate > 0 ? static_cast<double>(queued - trajectories) / rate : -1;
    std::fprintf(stderr, "\r%s: shards %d/%zu, trajectories %ld/%ld (%.2f/s, %ld dropped), ETA %s   ",
                 options->command.c_str(), shards_done, pending.size(), trajectories, queued, rate, dropped,
                 Duration(eta).c_str());
    std::fflush(stderr);
  }
  // one trajectory made or dropped
  void Count(const absl::Status& st, const TrajectoryRecord& record) {
    absl::MutexLock l(&mu);
    ++trajectories;
    if (st.ok()) {
      ++kept;
      steps += record.steps();
      detections += record.detections();
    } else {
      ++dropped;
    }
    Progress(false);
  }
};

// writes shard k's file (temporary name, then renamed), its manifest entry and the manifest
absl::Status WriteShard(Run& run, int k, const ShardBuilder& shard, std::vector<json> dropped) {
  const std::string bytes = shard.Serialize();
  if (absl::Status st = WriteAtomically(run.dir / ShardFile(k), bytes); !st.ok()) return st;
  json entry = {{"file", ShardFile(k)},
                {"index", k},
                {"trajectories", shard.trajectories()},
                {"steps", shard.steps()},
                {"detections", shard.detections()},
                {"dropped", static_cast<int>(dropped.size())},
                {"bytes", bytes.size()}};
  absl::MutexLock l(&run.mu);
  run.manifest->Finish(k, std::move(entry), std::move(dropped));
  run.bytes += static_cast<long>(bytes.size());
  ++run.shards_done;
  run.Progress(true);
  return WriteAtomically(run.dir / "manifest.json", run.manifest->Text());
}

// makes shard k: its trajectories, then the file
absl::Status MakeShard(Run& run, int k, const TrajectoryMaker& make) {
  const int begin = k * run.shard_size;
  const int end = std::min(run.selected, begin + run.shard_size);
  ShardBuilder shard;
  std::vector<json> dropped;
  TrajectoryRecord record;
  for (int i = begin; i < end && !run.failed; ++i) {
    std::string name;
    absl::Status st = make(i, &record, &name);
    if (!st.ok() && st.code() != absl::StatusCode::kFailedPrecondition) return st;
    if (st.ok()) {
      shard.Add(record);
    } else {
      dropped.push_back({{"task", name}, {"reason", std::string(st.message())}, {"shard", k}});
    }
    run.Count(st, record);
  }
  if (run.failed) return absl::OkStatus();
  return WriteShard(run, k, shard, std::move(dropped));
}

void Worker(Run& run, const WorkerFactory& factory) {
  absl::StatusOr<TrajectoryMaker> make = factory();  // on this thread
  if (!make.ok()) {
    run.Fail(make.status());
    return;
  }
  while (!run.failed) {
    const size_t i = run.next++;
    if (i >= run.pending.size()) return;
    if (absl::Status s = MakeShard(run, run.pending[i], *make); !s.ok()) {
      run.Fail(absl::Status(s.code(), absl::StrCat("shard ", run.pending[i], ": ", s.message())));
    }
  }
}

// --out: the folder, and the finished shards of an earlier run into *manifest
absl::Status OpenOutput(const std::string& out, const fs::path& dir, Manifest* manifest) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--out ", out, ": cannot create the folder: ", ec.message()));
  }
  if (!fs::exists(dir / "manifest.json")) return absl::OkStatus();
  absl::Status s = manifest->Resume(dir / "manifest.json");
  return s.ok() ? s : absl::Status(s.code(), absl::StrCat("--out: ", s.message()));
}

// the shards not yet in the folder into run->pending; returns their trajectories
long QueuePending(const Manifest& manifest, int shards, Run* run) {
  long queued = 0;
  for (int k = 0; k < shards; ++k) {
    if (manifest.Done(k, run->dir)) continue;
    run->pending.push_back(k);
    queued += std::min(run->shard_size, run->selected - k * run->shard_size);
  }
  return queued;
}

// makes the pending shards on `jobs` threads; returns the seconds taken
double MakePending(Run& run, const WorkerFactory& factory, int jobs) {
  run.start = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  threads.reserve(static_cast<size_t>(jobs));
  for (int j = 0; j < jobs; ++j) threads.emplace_back([&run, &factory] { Worker(run, factory); });
  for (std::thread& t : threads) t.join();
  return run.Elapsed();
}

// the run's one summary line on stdout
void PrintSummary(const Run& run, int skipped, double seconds, int jobs)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(run.mu) {
  const ShardRunOptions& o = *run.options;
  std::printf(
      "%s: %s -> %s: %d shards written, %d already there; %ld trajectories (%ld kept, %ld dropped), "
      "%ld steps, %ld detections, %.1f MB in %.1f s: %.2f trajectories/s, %.1f steps/s, %.0f bytes/step, %d "
      "jobs\n",
      o.command.c_str(), o.summary_head.c_str(), o.out.c_str(), run.shards_done, skipped, run.trajectories,
      run.kept, run.dropped, run.steps, run.detections, static_cast<double>(run.bytes) / 1e6, seconds,
      seconds > 0 ? static_cast<double>(run.trajectories) / seconds : 0.0,
      seconds > 0 ? static_cast<double>(run.steps) / seconds : 0.0,
      run.steps > 0 ? static_cast<double>(run.bytes) / static_cast<double>(run.steps) : 0.0, jobs);
}

// an error of the run on stderr; returns `code`
int Report(const ShardRunOptions& o, const absl::Status& s, int code, const char* note = "") {
  std::fprintf(stderr, "%s: %s%s\n", o.command.c_str(), std::string(s.message()).c_str(), note);
  return code;
}

}  // namespace

int RunShards(const ShardRunOptions& options, const ManifestParams& params, const WorkerFactory& factory) {
  Run run;
  run.options = &options;
  run.shard_size = params.shard_size;
  run.selected = params.selected;
  run.dir = options.out;
  const int shards = (params.selected + params.shard_size - 1) / params.shard_size;
  Manifest manifest(params);
  if (absl::Status s = OpenOutput(options.out, run.dir, &manifest); !s.ok()) return Report(options, s, 2);
  const long queued = QueuePending(manifest, shards, &run);
  const int skipped = shards - static_cast<int>(run.pending.size());
  if (run.pending.empty()) {
    absl::Status s = WriteAtomically(run.dir / "manifest.json", manifest.Text());
    if (!s.ok()) return Report(options, s, 1);
    std::printf("%s: all %d shards of %d trajectories are already in %s; nothing written\n",
                options.command.c_str(), shards, params.selected, options.out.c_str());
    return 0;
  }
  {
    absl::MutexLock l(&run.mu);
    run.manifest = &manifest;
    run.queued = queued;
  }
  const int jobs = std::min<int>(options.jobs, static_cast<int>(run.pending.size()));
  const double seconds = MakePending(run, factory, jobs);
  absl::MutexLock l(&run.mu);
  if (!options.quiet) std::fputc('\n', stderr);
  if (!run.error.ok()) return Report(options, run.error, 1, " (finished shards are kept; rerun to resume)");
  PrintSummary(run, skipped, seconds, jobs);
  return 0;
}

}  // namespace embert::datagen
