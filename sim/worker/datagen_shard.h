// The renderer of `embert-sim datagen`: expert trajectories replayed and
// rendered step by step into the records of the training shards
// (embert/datagen/shard.h, format "embert-datagen-1", docs/training.md).
#ifndef EMBERT_SIM_WORKER_DATAGEN_SHARD_H_
#define EMBERT_SIM_WORKER_DATAGEN_SHARD_H_

#include <memory>

#include "absl/status/status.h"
#include "embert/datagen/shard.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/perception.h"
#include "embert/sim/render/renderer.h"
#include "embert/sim/replay.h"

namespace embert::sim_worker {

using datagen::TrajectoryRecord;

// What one datagen thread renders with; the renderer's context is current on
// the thread that created it, so each thread owns one.
struct DatagenRenderer {
  std::unique_ptr<sim::render::Renderer> renderer;
  sim::render::Perception perception;
  sim::render::RenderScene scene;  // reused per step
  sim::render::Panorama panorama;  // reused per step
};

// Replays `episode`'s expert by object id, rendering the panorama before each
// step and after the last (the Stop step), into *out (cleared first).
// FailedPrecondition (the step, the action and why) when the expert fails in
// this simulator or the goal is not met: the trajectory is to be dropped.
// Other errors (rendering, world building) are not the trajectory's fault.
absl::Status RenderTrajectory(const sim::ReplayEpisode& episode, DatagenRenderer& r, TrajectoryRecord* out);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_DATAGEN_SHARD_H_
