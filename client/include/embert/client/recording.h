// Episode recordings (`--record DIR`): per step one frame with the front view
// (or all four views, front, right, back, left, side by side), the chosen box,
// the action and instruction text and the top-down map, written as an H.264
// MP4 that browsers play (OpenCV's FFmpeg writer with libx264, yuv420p, then
// remuxed with the index first) or, where no H.264 encoder is available or
// when asked, as numbered PNG frames; plus trajectory.json with every step.
//
//   DIR/<episode>/episode.mp4 | frames/000000.png ...
//   DIR/<episode>/trajectory.json
#ifndef EMBERT_CLIENT_RECORDING_H_
#define EMBERT_CLIENT_RECORDING_H_

#include <string>

#include "absl/status/statusor.h"
#include "embert/client/episode_runner.h"

namespace embert::client {

enum class RecordFormat { kMp4, kPng };
enum class RecordViews { kFront, kAll };

struct RecordOptions {
  RecordFormat format = RecordFormat::kMp4;
  // kAll needs the run's frames of all four views (EpisodeRunOptions.all_views);
  // a view without a frame is drawn grey
  RecordViews views = RecordViews::kFront;
};

struct RecordingInfo {
  std::string dir;         // the episode's folder
  std::string video;       // the MP4 path, or "" for PNG frames
  std::string frames_dir;  // the PNG folder, or ""
  int frames = 0;
};

// A folder name for an episode: the ref with '/' turned into '__' plus the annotation.
std::string EpisodeFolderName(const std::string& task, int annotation);

// Writes the recording of `result` (run with frames) under `root`. The frame
// of step k shows the observation the action of step k was chosen on.
absl::StatusOr<RecordingInfo> WriteRecording(const std::string& root, const EpisodeRunResult& result,
                                             const std::string& agent, const RecordOptions& options);
// The front view only, in `format`.
absl::StatusOr<RecordingInfo> WriteRecording(const std::string& root, const EpisodeRunResult& result,
                                             const std::string& agent, RecordFormat format);

// trajectory.json's text: {"task", "annotation", "agent", "task_type", "goal",
// "instructions", "success", "gc_met", "gc_total", "steps", "expert_steps",
// "failures", "end_reason", "trajectory": [{"step", "action", "view",
// "detection", "box", "object_prob", "object_logit",
// "nav_view", "nav_target", "candidates",
// "instruction_index", "instruction",
// "revisions" (["rule:detail", ...]), "success",
// "failure", "target"}]}
std::string TrajectoryJson(const EpisodeRunResult& result, const std::string& agent);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_RECORDING_H_
