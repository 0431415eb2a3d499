#include "embert/client/recording.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "embert/client/eval_report.h"
#include "embert/client/mp4_faststart.h"
#include "nlohmann/json.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "opencv2/videoio.hpp"

namespace embert::client {
namespace {

constexpr int kPanel = 300;    // front view and map are 300x300
constexpr int kTextRows = 84;  // caption band under them
constexpr double kFps = 2.0;

cv::Mat DecodeOr(const std::string& png, const cv::Scalar& fill) {
  if (!png.empty()) {
    std::vector<uint8_t> bytes(png.begin(), png.end());
    cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
    if (!img.empty()) {
      if (img.cols != kPanel || img.rows != kPanel) cv::resize(img, img, cv::Size(kPanel, kPanel));
      return img;
    }
  }
  return cv::Mat(kPanel, kPanel, CV_8UC3, fill);
}

// long instructions wrap onto a second line
void PutLine(cv::Mat& img, const std::string& text, int row, const cv::Scalar& colour) {
  cv::putText(img, text.substr(0, 95), cv::Point(6, row), cv::FONT_HERSHEY_SIMPLEX, 0.42, colour, 1,
              cv::LINE_AA);
}

constexpr const char* kViewNames[] = {"front", "right", "back", "left"};

// the step's frame of view v (grey when the run kept none), labelled, with the chosen box
cv::Mat ViewPanel(const StepRecord& s, int v, bool label) {
  const std::string none;
  const std::string& png =
      v < static_cast<int>(s.view_pngs.size()) ? s.view_pngs[static_cast<size_t>(v)] : none;
  cv::Mat panel = DecodeOr(png, cv::Scalar(60, 60, 60));
  if (s.view == v && s.box[2] > s.box[0]) {
    const cv::Scalar colour = s.success ? cv::Scalar(60, 220, 60) : cv::Scalar(40, 40, 230);
    cv::rectangle(panel, cv::Point(static_cast<int>(s.box[0]), static_cast<int>(s.box[1])),
                  cv::Point(static_cast<int>(s.box[2]) - 1, static_cast<int>(s.box[3]) - 1), colour, 2);
  }
  if (label) PutLine(panel, kViewNames[v], 16, cv::Scalar(240, 240, 240));
  return panel;
}

int PanelCount(RecordViews views) { return views == RecordViews::kAll ? 5 : 2; }

cv::Mat ComposeFrame(const EpisodeRunResult& r, const StepRecord& s, RecordViews views) {
  const int panels = PanelCount(views);
  cv::Mat frame(kPanel + kTextRows, panels * kPanel, CV_8UC3, cv::Scalar(20, 20, 20));
  for (int v = 0; v + 1 < panels; ++v) {
    ViewPanel(s, v, views == RecordViews::kAll).copyTo(frame(cv::Rect(v * kPanel, 0, kPanel, kPanel)));
  }
  DecodeOr(s.top_down_png, cv::Scalar(40, 40, 40))
      .copyTo(frame(cv::Rect((panels - 1) * kPanel, 0, kPanel, kPanel)));
  std::string action = absl::StrCat("step ", s.step, "  ", s.action);
  if (!s.target.empty()) absl::StrAppend(&action, "  -> ", s.target.substr(0, s.target.find('|')));
  absl::StrAppend(&action, s.success ? "  ok" : "  FAILED");
  for (const std::string& rev : s.revisions) absl::StrAppend(&action, "  (", rev, ")");
  PutLine(frame, action, kPanel + 18, s.success ? cv::Scalar(230, 230, 230) : cv::Scalar(90, 90, 255));
  if (!s.failure.empty()) PutLine(frame, s.failure, kPanel + 36, cv::Scalar(90, 90, 255));
  const std::string instr =
      s.instruction.empty() && s.instruction_index < static_cast<int>(r.instructions.size())
          ? r.instructions[static_cast<size_t>(s.instruction_index)]
          : s.instruction;
  PutLine(frame, absl::StrCat("[", s.instruction_index, "] ", instr), kPanel + 56, cv::Scalar(200, 220, 120));
  PutLine(frame, absl::StrCat("goal: ", r.goal), kPanel + 76, cv::Scalar(170, 170, 170));
  return frame;
}

// H.264 through OpenCV's FFmpeg writer (libx264, yuv420p); false where it has no H.264 encoder
bool OpenH264(cv::VideoWriter& video, const std::string& path, const cv::Size& size) {
  return video.open(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), kFps, size);
}

}  // namespace

std::string EpisodeFolderName(const std::string& task, int annotation) {
  return absl::StrCat(absl::StrReplaceAll(task, {{"/", "__"}}), "__ann", annotation);
}

std::string TrajectoryJson(const EpisodeRunResult& r, const std::string& agent) {
  nlohmann::json steps = nlohmann::json::array();
  for (const StepRecord& s : r.trajectory) {
    steps.push_back({{"step", s.step},
                     {"action", s.action},
                     {"view", s.view},
                     {"detection", s.detection},
                     {"box", {s.box[0], s.box[1], s.box[2], s.box[3]}},
                     {"object_prob", s.object_prob},
                     {"object_logit", s.object_logit},
                     {"nav_view", s.nav_view},
                     {"nav_target", s.nav_target},
                     {"candidates", s.candidates},
                     {"instruction_index", s.instruction_index},
                     {"instruction", s.instruction},
                     {"revisions", s.revisions},
                     {"success", s.success},
                     {"failure", s.failure},
                     {"target", s.target}});
  }
  nlohmann::json j = EpisodeOutcomeJson(r);
  j.update({{"agent", agent}, {"goal", r.goal}, {"instructions", r.instructions}, {"trajectory", steps}});
  return j.dump(2);
}

absl::StatusOr<RecordingInfo> WriteRecording(const std::string& root, const EpisodeRunResult& r,
                                             const std::string& agent, RecordFormat format) {
  RecordOptions options;
  options.format = format;
  return WriteRecording(root, r, agent, options);
}

absl::StatusOr<RecordingInfo> WriteRecording(const std::string& root, const EpisodeRunResult& r,
                                             const std::string& agent, const RecordOptions& options) {
  namespace fs = std::filesystem;
  RecordingInfo info;
  info.dir = (fs::path(root) / EpisodeFolderName(r.task, r.annotation)).string();
  std::error_code ec;
  fs::create_directories(info.dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create ", info.dir, ": ", ec.message()));
  const cv::Size size(PanelCount(options.views) * kPanel, kPanel + kTextRows);
  cv::VideoWriter video;
  // written beside, then remuxed into episode.mp4 with its index first
  const std::string encoded = (fs::path(info.dir) / "episode.encoding.mp4").string();
  if (options.format == RecordFormat::kMp4) {
    info.video = (fs::path(info.dir) / "episode.mp4").string();
    if (!OpenH264(video, encoded, size)) info.video.clear();  // no H.264 encoder here: PNG frames instead
  }
  if (info.video.empty()) {
    info.frames_dir = (fs::path(info.dir) / "frames").string();
    fs::create_directories(info.frames_dir, ec);
    if (ec) return absl::InternalError(absl::StrCat("cannot create ", info.frames_dir));
  }
  for (const StepRecord& s : r.trajectory) {
    cv::Mat frame = ComposeFrame(r, s, options.views);
    if (video.isOpened()) {
      video.write(frame);
    } else {
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.png", s.step);
      const std::string path = (fs::path(info.frames_dir) / name).string();
      if (!cv::imwrite(path, frame)) return absl::InternalError(absl::StrCat("cannot write ", path));
    }
    ++info.frames;
  }
  if (video.isOpened()) {
    video.release();
    absl::Status moved = RemuxFaststart(encoded, info.video);
    fs::remove(encoded, ec);
    if (!moved.ok()) return moved;
  }
  const std::string traj = (fs::path(info.dir) / "trajectory.json").string();
  std::ofstream out(traj);
  out << TrajectoryJson(r, agent) << "\n";
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", traj));
  return info;
}

}  // namespace embert::client
