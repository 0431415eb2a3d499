// Panoramas per second (4 views rendered + read back + perception) on ALFRED
// valid_seen scenes. llvmpipe runs on one thread unless LP_NUM_THREADS is set;
// CPU time is the whole process (llvmpipe rasterises on its own thread), so
// panoramas/s is per CPU-second of one core:
//   LP_NUM_THREADS=1 taskset -c 0 build/bin/embert_render_benchmark
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <memory>

#include "embert/sim/alfred.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/panorama_cache.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/world.h"

namespace {

namespace sim = embert::sim;
namespace render = embert::sim::render;

struct Fixture {
  std::unique_ptr<render::Renderer> renderer;
  render::Perception perception;
  std::vector<render::RenderScene> scenes;
  std::vector<render::CameraPose> cameras;
};

// the world at the start and the middle of every 25th valid_seen trajectory
Fixture& Shared() {
  static Fixture* f = [] {
    auto* fx = new Fixture();
    auto r = render::Renderer::Create({});
    if (!r.ok()) return fx;
    fx->renderer = std::move(*r);
    auto valid = sim::AlfredSource::Create(sim::DefaultAlfredRoot(), "valid_seen");
    if (!valid.ok()) return fx;
    for (int i = 0; i < (*valid)->size(); i += 25) {
      auto ep = (*valid)->Load(i);
      if (!ep.ok()) continue;
      auto w = sim::World::Create(ep->scene);
      if (!w.ok()) continue;
      const render::RoomGeometry room = render::BuildRoomGeometry(**w, ep->scene.reachable);
      for (size_t s = 0; s <= ep->expert.size() / 2; ++s) {
        if (s == 0 || s == ep->expert.size() / 2) {
          fx->scenes.emplace_back();
          render::BuildRenderScene(**w, room, &fx->scenes.back());
          fx->cameras.push_back(render::CameraOf(**w));
        }
        sim::Action a;
        a.type = ep->expert[s].type;
        if (sim::IsInteraction(a.type)) a.object = (*w)->FindById(ep->expert[s].target_id);
        (*w)->Act(a);
      }
    }
    return fx;
  }();
  return *f;
}

void BM_Panorama(benchmark::State& state) {
  Fixture& f = Shared();
  if (!f.renderer || f.scenes.empty()) {
    state.SkipWithError("no renderer or no ALFRED scenes");
    return;
  }
  render::Panorama pano;
  size_t i = 0, detections = 0;
  for (auto _ : state) {
    const size_t k = i++ % f.scenes.size();
    if (!render::RenderPanorama(*f.renderer, f.perception, f.scenes[k], f.cameras[k], &pano).ok()) {
      state.SkipWithError("render failed");
      return;
    }
    for (const auto& v : pano.views) detections += v.detections.size();
  }
  state.counters["panoramas/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["detections/pano"] =
      static_cast<double>(detections) / static_cast<double>(state.iterations());
  state.SetLabel(f.renderer->context().gl_renderer());
}
BENCHMARK(BM_Panorama)->Unit(benchmark::kMillisecond)->MinTime(3.0)->MeasureProcessCPUTime();

// the panorama after a 90 deg turn in an unchanged scene, through an episode's
// PanoramaCache: the four views are the last four reordered, nothing is drawn
// (the full render of each scene's first panorama is outside the timing)
void BM_PanoramaAfterTurn(benchmark::State& state) {
  Fixture& f = Shared();
  if (!f.renderer || f.scenes.empty()) {
    state.SkipWithError("no renderer or no ALFRED scenes");
    return;
  }
  render::PanoramaCache cache;
  size_t i = 0, reused = 0;
  render::CameraPose cam;
  for (auto _ : state) {
    const size_t k = (i / 4) % f.scenes.size();
    if (i++ % 4 == 0) {
      state.PauseTiming();
      cam = f.cameras[k];
      if (!cache.Update(*f.renderer, f.perception, f.scenes[k], cam).ok())
        state.SkipWithError("render failed");
      state.ResumeTiming();
    }
    cam.yaw_deg = std::fmod(cam.yaw_deg + 90.0f, 360.0f);
    if (!cache.Update(*f.renderer, f.perception, f.scenes[k], cam).ok()) {
      state.SkipWithError("render failed");
      return;
    }
    reused += static_cast<size_t>(cache.reused_views());
  }
  state.counters["panoramas/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["reused/pano"] = static_cast<double>(reused) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PanoramaAfterTurn)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->MeasureProcessCPUTime();

void BM_RenderAndReadBack(benchmark::State& state) {
  Fixture& f = Shared();
  if (!f.renderer || f.scenes.empty()) {
    state.SkipWithError("no renderer or no ALFRED scenes");
    return;
  }
  render::RenderedView view;
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ % f.scenes.size();
    render::CameraPose cam = f.cameras[k];
    cam.yaw_deg += static_cast<float>(90 * (i % 4));
    benchmark::DoNotOptimize(f.renderer->Render(f.scenes[k], cam, &view));
  }
  state.counters["views/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderAndReadBack)->Unit(benchmark::kMillisecond)->MinTime(2.0)->MeasureProcessCPUTime();

void BM_PerceptionPerView(benchmark::State& state) {
  Fixture& f = Shared();
  if (!f.renderer || f.scenes.empty()) {
    state.SkipWithError("no renderer or no ALFRED scenes");
    return;
  }
  // front views rendered once; perception alone is timed (36 detections at most)
  std::vector<render::RenderedView> views(f.scenes.size());
  for (size_t k = 0; k < views.size(); ++k) {
    (void)f.renderer->Render(f.scenes[k], f.cameras[k], &views[k]);
  }
  std::vector<render::Detection> dets;
  size_t i = 0, n = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        f.perception.Detect(views[i++ % views.size()], render::kMaxFrontDetections, &dets));
    n += dets.size();
  }
  state.counters["detections/view"] = static_cast<double>(n) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PerceptionPerView)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->MeasureProcessCPUTime();

}  // namespace

int main(int argc, char** argv) {
  // one llvmpipe thread unless the caller chose otherwise
  setenv("LP_NUM_THREADS", "1", 0);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
