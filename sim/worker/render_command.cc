// embert-sim render: pictures of one episode at one step, for people.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "commands.h"
#include "embert/rpc/task_name.h"
#include "embert/sim/alfred.h"
#include "embert/sim/world.h"
#include "named_task.h"
#ifdef EMBERT_WITH_RENDERING
#include "embert/sim/render/debug_images.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/world_scene.h"
#endif

namespace embert::sim_worker {
namespace {

namespace fs = std::filesystem;
#ifdef EMBERT_WITH_RENDERING
namespace render = embert::sim::render;
#endif

struct RenderArgs {
  std::string task;
  int step = 0;
  std::string out;
  std::string alfred_root;
  std::string egl = "auto";
};

// --task in any of the forms every command takes (embert/rpc/task_name.h)
absl::StatusOr<sim::ReplayEpisode> LoadTask(const RenderArgs& args) {
  absl::StatusOr<rpc::TaskName> task = rpc::ParseTaskName("--task", args.task);
  if (!task.ok()) return task.status();
  return LoadNamedTask(*task, args.alfred_root);
}

#ifndef EMBERT_WITH_RENDERING
int RunRender(const RenderArgs& args) {
  (void)LoadTask;
  std::fprintf(stderr, "render %s: this embert-sim was built with EMBERT_WITH_RENDERING=OFF\n",
               args.task.c_str());
  return 2;
}
#else
int RunRender(const RenderArgs& args) {
  absl::StatusOr<sim::ReplayEpisode> episode = LoadTask(args);
  if (!episode.ok()) {
    std::fprintf(stderr, "render: %s\n", std::string(episode.status().message()).c_str());
    // a name in none of the forms is a usage error; a task that cannot be loaded a failure
    return episode.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  absl::StatusOr<std::unique_ptr<sim::World> > world = sim::World::Create(episode->scene);
  if (!world.ok()) {
    std::fprintf(stderr, "render: world: %s\n", std::string(world.status().message()).c_str());
    return 1;
  }
  sim::World& w = **world;
  const render::RoomGeometry room = render::BuildRoomGeometry(w, episode->scene.reachable);
  // the expert's first K steps, by object id
  std::vector<sim::AgentPose> path = {w.agent()};
  const int steps = std::clamp(args.step, 0, static_cast<int>(episode->expert.size()));
  std::string last = "start";
  for (int i = 0; i < steps; ++i) {
    const sim::ExpertStep& e = episode->expert[static_cast<size_t>(i)];
    sim::Action a;
    a.type = e.type;
    a.object = e.target_id.empty() ? sim::kNoObject : w.FindById(e.target_id);
    const sim::ActionResult r = w.Act(a);
    last = absl::StrCat(sim::ActionName(e.type), r.success ? " ok" : " failed: ", r.message);
    path.push_back(w.agent());
  }
  render::RendererOptions opts;
  absl::StatusOr<render::EglPlatform> platform = render::ParseEglPlatform(args.egl);
  if (!platform.ok()) {
    std::fprintf(stderr, "render: %s\n", std::string(platform.status().message()).c_str());
    return 2;
  }
  opts.platform = *platform;
  absl::StatusOr<std::unique_ptr<render::Renderer> > renderer = render::Renderer::Create(opts);
  if (!renderer.ok()) {
    std::fprintf(stderr, "render: %s\n", std::string(renderer.status().message()).c_str());
    return 1;
  }
  render::RenderScene scene;
  render::BuildRenderScene(w, room, &scene);
  render::Perception perception;
  render::Panorama pano;
  if (absl::Status s = render::RenderPanorama(**renderer, perception, scene, render::CameraOf(w), &pano);
      !s.ok()) {
    std::fprintf(stderr, "render: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::error_code ec;
  fs::create_directories(args.out, ec);
  const char* names[render::kPanoramaViews] = {"front", "right", "back", "left"};
  std::vector<std::pair<std::string, render::Image> > files;
  std::vector<render::Image> strip;
  for (int v = 0; v < render::kPanoramaViews; ++v) {
    render::Image im = render::ViewImage(pano.views[v].frame);
    strip.push_back(im);
    files.emplace_back(absl::StrCat("view_", names[v], ".png"), std::move(im));
  }
  files.emplace_back("panorama.png", render::HorizontalStrip(strip));
  files.emplace_back("instances_front.png", render::InstanceFalseColour(pano.views[0].frame));
  files.emplace_back("detections_front.png",
                     render::DetectionOverlay(pano.views[0].frame, pano.views[0].detections));
  files.emplace_back("topdown.png", render::TopDownMap(w, room, episode->scene.reachable, path));
  for (const auto& [file, image] : files) {
    if (absl::Status s = render::WritePng((fs::path(args.out) / file).string(), image); !s.ok()) {
      std::fprintf(stderr, "render: %s\n", std::string(s.message()).c_str());
      return 1;
    }
  }
  std::printf("%s step %d/%zu (%s), renderer %s via %s\n", episode->name.c_str(), steps,
              episode->expert.size(), last.c_str(), (*renderer)->context().gl_renderer().c_str(),
              (*renderer)->context().platform_name().c_str());
  for (int v = 0; v < render::kPanoramaViews; ++v) {
    std::printf("  %-5s %2zu detections\n", names[v], pano.views[v].detections.size());
  }
  std::printf("wrote %zu PNGs to %s\n", files.size(), args.out.c_str());
  return 0;
}
#endif  // EMBERT_WITH_RENDERING

}  // namespace

void AddRenderCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Write PNGs of an episode at a step: four views, instances, detections, map");
  cmd->add_option(
         "--task", args->task,
         "<split>/<task>/<trial> under --alfred, the path of a trial folder or its traj_data.json, or "
         "a procedural task generated/<split>/<seed>[/<task_type>]")
      ->required();
  cmd->add_option("--step", args->step, "expert steps to replay first (0 = start)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->add_option(
      "--alfred,--alfred-root", args->alfred_root,
      "ALFRED root (default: the folder above json_2.1.0 in a --task path, else $EMBERT_ALFRED_DIR or "
      "data/alfred)");
  cmd->add_option("--egl", args->egl, "EGL platform: auto, surfaceless or device");
  cmd->callback([args, exit_code] { *exit_code = RunRender(*args); });
}

}  // namespace embert::sim_worker
