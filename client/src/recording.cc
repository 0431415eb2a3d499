#include "embert/client/recording.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "embert/client/eval_report.h"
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

cv::Mat ComposeFrame(const EpisodeRunResult& r, const StepRecord& s) {
  cv::Mat frame(kPanel + kTextRows, 2 * kPanel, CV_8UC3, cv::Scalar(20, 20, 20));
  cv::Mat front = DecodeOr(s.front_png, cv::Scalar(60, 60, 60));
  if (s.view == 0 && s.box[2] > s.box[0]) {
    const cv::Scalar colour = s.success ? cv::Scalar(60, 220, 60) : cv::Scalar(40, 40, 230);
    cv::rectangle(front, cv::Point(static_cast<int>(s.box[0]), static_cast<int>(s.box[1])),
                  cv::Point(static_cast<int>(s.box[2]) - 1, static_cast<int>(s.box[3]) - 1), colour, 2);
  }
  front.copyTo(frame(cv::Rect(0, 0, kPanel, kPanel)));
  DecodeOr(s.top_down_png, cv::Scalar(40, 40, 40)).copyTo(frame(cv::Rect(kPanel, 0, kPanel, kPanel)));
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
  namespace fs = std::filesystem;
  RecordingInfo info;
  info.dir = (fs::path(root) / EpisodeFolderName(r.task, r.annotation)).string();
  std::error_code ec;
  fs::create_directories(info.dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create ", info.dir, ": ", ec.message()));
  const cv::Size size(2 * kPanel, kPanel + kTextRows);
  cv::VideoWriter video;
  if (format == RecordFormat::kMp4) {
    info.video = (fs::path(info.dir) / "episode.mp4").string();
    video.open(info.video, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), kFps, size);
    if (!video.isOpened()) info.video.clear();  // no MP4 encoder here: PNG frames instead
  }
  if (info.video.empty()) {
    info.frames_dir = (fs::path(info.dir) / "frames").string();
    fs::create_directories(info.frames_dir, ec);
    if (ec) return absl::InternalError(absl::StrCat("cannot create ", info.frames_dir));
  }
  for (const StepRecord& s : r.trajectory) {
    cv::Mat frame = ComposeFrame(r, s);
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
  video.release();
  const std::string traj = (fs::path(info.dir) / "trajectory.json").string();
  std::ofstream out(traj);
  out << TrajectoryJson(r, agent) << "\n";
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", traj));
  return info;
}

}  // namespace embert::client
