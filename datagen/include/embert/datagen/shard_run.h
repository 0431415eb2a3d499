// One run that fills a shard folder (manifest.json, shard-KKKKK.safetensors):
// the selection cut into shards of shard_size trajectories, the shards not
// yet in the folder made on `jobs` threads (each thread whole shards, in
// order), each shard written when its last trajectory is in, the manifest
// after each shard, so that an interrupted run resumes. `embert-sim datagen`
// and `embert dagger` differ only in how a trajectory is made.
#ifndef EMBERT_DATAGEN_SHARD_RUN_H_
#define EMBERT_DATAGEN_SHARD_RUN_H_

#include <functional>
#include <string>

#include "absl/status/statusor.h"
#include "embert/datagen/manifest.h"
#include "embert/datagen/shard.h"

namespace embert::datagen {

// Makes trajectory `i` of the selection (0-based) into *out, and names it
// into *name (also when it fails). FailedPrecondition drops the trajectory,
// its message the reason the manifest gives; any other error stops the run.
using TrajectoryMaker = std::function<absl::Status(int i, TrajectoryRecord* out, std::string* name)>;

// Called once on each worker thread before its first trajectory (a renderer
// is current on the thread that made it); an error stops the run.
using WorkerFactory = std::function<absl::StatusOr<TrajectoryMaker>()>;

struct ShardRunOptions {
  std::string command;  // "datagen": the progress and summary lines' prefix
  std::string out;      // the folder (--out)
  int jobs = 1;
  bool quiet = false;        // no progress line on stderr
  std::string summary_head;  // "alfred train": what the summary line says was made
};

// Runs the shards `params` describes into `options.out`; returns the exit
// code: 0, 1 for an error of the run (finished shards are kept), 2 for an
// --out that cannot be opened or was written by another run. Prints one
// summary line on stdout, errors on stderr.
int RunShards(const ShardRunOptions& options, const ManifestParams& params, const WorkerFactory& factory);

}  // namespace embert::datagen

#endif  // EMBERT_DATAGEN_SHARD_RUN_H_
