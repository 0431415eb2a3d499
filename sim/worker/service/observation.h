// Rendering an episode's observation into the wire format: the four-view
// panorama with detections (boxes, RLE masks, visual features, optional
// labels), optionally the frames as PNG and a top-down map of the room.
#ifndef EMBERT_SIM_WORKER_SERVICE_OBSERVATION_H_
#define EMBERT_SIM_WORKER_SERVICE_OBSERVATION_H_

#include <string>

#include "absl/status/status.h"
#include "embert/v1/sim.pb.h"
#include "service/episode.h"
#include "service/render_pool.h"

namespace embert::sim_worker {

struct ObserveOptions {
  bool frames = false;  // PNG of each view and the top-down map
  bool labels = false;  // ground-truth class and id on each detection
};

// Renders the panorama at the episode's current state on `slot` (reusing the
// views of the episode's last panorama that cannot have changed), stores the
// front view's instance map in the episode (for the next mask interaction)
// and fills *out. Errors are the renderer's.
absl::Status Observe(Episode& episode, RenderSlot& slot, const ObserveOptions& options, v1::Observation* out);

// The wire panorama of a rendered one, taken at the world's current pose:
// perception's detections (boxes converted to the wire's pixel edges, RLE
// masks, features, labels when asked) and PNG frames when asked. Clears *out.
void PanoramaToWire(const sim::render::Panorama& panorama, const sim::World& world,
                    const ObserveOptions& options, v1::Panorama* out);

// A top-down map of the room: reachable cells, objects as boxes (receptacles
// darker), the agent's path and its pose as an arrow; PNG bytes.
std::string TopDownPng(const Episode& episode);

// RGB [height, width, 3] -> PNG bytes.
std::string EncodePng(const uint8_t* rgb, int width, int height);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_OBSERVATION_H_
