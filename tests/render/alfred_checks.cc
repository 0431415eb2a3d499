#include "alfred_checks.h"

#include <cmath>
#include <limits>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "embert/sim/episode.h"
#include "embert/sim/layout.h"
#include "embert/sim/render/camera.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/world_scene.h"
#include "embert/sim/task.h"
#include "embert/sim/world.h"

namespace embert::render_checks {
namespace {

namespace render = sim::render;

// "Class at (x, y, z) size (...) in Parent at (...) size (...)"
std::string Where(const sim::World& w, sim::ObjectHandle h) {
  auto one = [](const sim::Object& o) {
    return absl::StrFormat("%s at (%.2f %.2f %.2f) size (%.2f %.2f %.2f)", sim::ClassName(o.cls), o.center.x,
                           o.center.y, o.center.z, o.extents.x, o.extents.y, o.extents.z);
  };
  const sim::Object* o = w.Get(h);
  if (o == nullptr) return "no such object";
  std::string s = one(*o);
  if (const sim::Object* p = w.Get(o->parent)) absl::StrAppend(&s, " in ", one(*p));
  const sim::Vec3 c = w.CameraPosition();
  absl::StrAppendFormat(&s, "; camera (%.2f %.2f %.2f) yaw %d horizon %d", c.x, c.y, c.z, w.agent().yaw,
                        w.agent().horizon);
  return s;
}

// Why a target has no pixels: what covers the projection of its centre in the
// front view, and how the target and that cover are drawn.
std::string WhyNoPixels(const sim::World& w, const render::RenderScene& scene,
                        const render::RenderedView& view, sim::ObjectHandle t) {
  const sim::Object* o = w.Get(t);
  if (o == nullptr) return "no such object";
  auto drawn = [&](sim::ObjectHandle h) -> std::string {
    for (const render::RenderInstance& r : scene.instances) {
      if (r.handle != h) continue;
      return absl::StrFormat("drawn %s(%.2f %.2f %.2f) size (%.2f %.2f %.2f) yaw %.0f",
                             r.visible ? "" : "INVISIBLE ", r.center[0], r.center[1], r.center[2],
                             r.extents[0], r.extents[1], r.extents[2], r.yaw_deg);
    }
    return "not drawn";
  };
  std::string s = absl::StrCat("target ", drawn(t));
  const render::Vec3f c = {static_cast<float>(o->center.x), static_cast<float>(o->center.y),
                           static_cast<float>(o->center.z)};
  const auto px = render::ProjectToPixel(render::CameraOf(w), c);
  if (!px) return absl::StrCat(s, "; centre behind the camera");
  const int col = static_cast<int>((*px)[0]), row = static_cast<int>((*px)[1]);
  if (col < 0 || row < 0 || col >= view.instances.width || row >= view.instances.height) {
    return absl::StrFormat("%s; centre off screen at (%d, %d)", s, col, row);
  }
  const sim::ObjectHandle cover = view.instances.handles[row * view.instances.width + col];
  const sim::Object* k = w.Get(cover);
  if (k == nullptr) return absl::StrFormat("%s; centre (%d, %d) covered by the room shell", s, col, row);
  return absl::StrFormat("%s; centre (%d, %d) covered by %s (%s%s)", s, col, row, k->id, drawn(cover),
                         o->parent == cover ? ", its parent" : "");
}

}  // namespace

void CheckEpisode(const sim::ReplayEpisode& episode, render::Renderer& renderer, AgreementCounts* agreement,
                  MaskReplayCounts* replay) {
  auto by_id = sim::World::Create(episode.scene);
  sim::EpisodeOptions options;
  options.expert_length = static_cast<int>(episode.expert.size());
  auto by_mask = sim::Episode::Create(episode.scene, episode.task, options);
  replay->episodes++;
  if (!by_id.ok() || !by_mask.ok()) {
    replay->failures.push_back(absl::StrCat(episode.name, " load: ", by_id.status().message()));
    return;
  }
  sim::World& wi = **by_id;
  sim::Episode& em = **by_mask;
  const render::RoomGeometry room = render::BuildRoomGeometry(wi, episode.scene.reachable);
  render::RenderScene scene;
  render::RenderedView front;
  for (size_t i = 0; i < episode.expert.size(); ++i) {
    const sim::ExpertStep& e = episode.expert[i];
    const bool interaction = sim::IsInteraction(e.type);
    // agreement, in the expert's own states
    if (interaction) {
      const sim::ObjectHandle t = wi.FindById(e.target_id);
      if (t != sim::kNoObject) {
        render::BuildRenderScene(wi, room, &scene);
        if (renderer.Render(scene, render::CameraOf(wi), &front).ok()) {
          const int64_t pixels = sim::MaskOfObject(front.instances, t).Count();
          // range is the World's rule, not a rendering question: both sides share it
          const std::string why = wi.WhyNotVisible(t);
          const bool rendered = pixels > 0 && !absl::StartsWith(why, "too far");
          const bool geometric = why.empty();
          agreement->interactions++;
          if (rendered == geometric) {
            agreement->agree++;
          } else {
            (rendered ? agreement->rendered_only : agreement->geometric_only)++;
            agreement->disagreements.push_back(absl::StrCat(
                episode.name, " step ", i, " ", sim::ActionName(e.type), " ", sim::ClassName(wi.Get(t)->cls),
                ": ", pixels, " px, world: ", geometric ? "visible" : why, "; ", Where(wi, t)));
          }
        }
      }
    }
    sim::Action a;
    a.type = e.type;
    a.object = interaction ? wi.FindById(e.target_id) : sim::kNoObject;
    wi.Act(a);
    // the same step through the rendered mask of its target, with ALFRED's
    // episode limits (failed steps count, the 10th ends it) as replay by id has
    if (em.done()) continue;
    sim::Action m;
    m.type = e.type;
    sim::PixelMask mask;
    if (interaction) {
      const sim::ObjectHandle t = em.world().FindById(e.target_id);
      render::BuildRenderScene(em.world(), room, &scene);
      if (!renderer.Render(scene, render::CameraOf(em.world()), &front).ok()) break;
      mask = sim::MaskOfObject(front.instances, t);
      m.instances = &front.instances;
      m.mask = &mask;
    }
    std::string no_pixels;
    if (interaction && mask.Count() == 0) {
      const sim::ObjectHandle t = em.world().FindById(e.target_id);
      const std::string why = em.world().WhyNotVisible(t);
      no_pixels = absl::StrCat("; world: ", why.empty() ? "visible" : why, "; ", Where(em.world(), t), "; ",
                               WhyNoPixels(em.world(), scene, front, t));
    }
    const sim::StepOutcome r = em.Step(m);
    if (!r.result.success) {
      replay->failures.push_back(absl::StrCat(episode.name, " step ", i, " ", sim::ActionName(e.type), ": ",
                                              sim::FailureName(r.result.reason), " ", r.result.message,
                                              no_pixels));
    }
  }
  em.Step(sim::Action{sim::ActionType::kStop});
  const bool by_id_ok = sim::ReplayExpert(episode).metrics.success;
  if (by_id_ok) replay->by_id_success++;
  if (em.Metrics().success) {
    replay->success++;
    if (by_id_ok) replay->success_of_by_id++;
  } else {
    replay->failures.push_back(
        absl::StrCat(episode.name, ": goal not met", by_id_ok ? " (LOST: met when replayed by id)" : ""));
  }
}

void CollectFeatures(const sim::ReplayEpisode& episode, render::Renderer& renderer,
                     render::Perception& perception, int stride, int min_area, FeatureSet* out) {
  auto world = sim::World::Create(episode.scene);
  if (!world.ok()) return;
  sim::World& w = **world;
  const render::RoomGeometry room = render::BuildRoomGeometry(w, episode.scene.reachable);
  render::RenderScene scene;
  render::Panorama pano;
  for (size_t i = 0; i <= episode.expert.size(); ++i) {
    if (i % static_cast<size_t>(stride) == 0) {
      render::BuildRenderScene(w, room, &scene);
      if (render::RenderPanorama(renderer, perception, scene, render::CameraOf(w), &pano).ok()) {
        for (const render::PanoramaView& v : pano.views) {
          for (const render::Detection& d : v.detections) {
            if (d.area < min_area) continue;
            out->features.push_back(d.features);
            out->labels.push_back(d.label_class);
          }
        }
      }
    }
    if (i == episode.expert.size()) break;
    sim::Action a;
    a.type = episode.expert[i].type;
    if (sim::IsInteraction(a.type)) a.object = w.FindById(episode.expert[i].target_id);
    w.Act(a);
  }
}

ClassifierResult NearestCentroid(const FeatureSet& train, const FeatureSet& test) {
  constexpr int D = render::kVisualFeatureDim;
  ClassifierResult r;
  r.train = static_cast<int>(train.features.size());
  r.test = static_cast<int>(test.features.size());
  if (train.features.empty()) return r;
  // standardise by the train statistics: [D]
  std::vector<double> mean(D, 0.0), sd(D, 0.0);
  for (const auto& f : train.features) {
    for (int k = 0; k < D; ++k) mean[k] += f[k];
  }
  for (int k = 0; k < D; ++k) mean[k] /= r.train;
  for (const auto& f : train.features) {
    for (int k = 0; k < D; ++k) sd[k] += (f[k] - mean[k]) * (f[k] - mean[k]);
  }
  for (int k = 0; k < D; ++k) sd[k] = std::sqrt(sd[k] / r.train) + 1e-6;
  // class centroids: [C, D]
  std::map<std::string, std::pair<std::vector<double>, int>> centroids;
  for (size_t i = 0; i < train.features.size(); ++i) {
    auto& [sum, n] = centroids[train.labels[i]];
    if (sum.empty()) sum.assign(D, 0.0);
    for (int k = 0; k < D; ++k) sum[k] += (train.features[i][k] - mean[k]) / sd[k];
    ++n;
  }
  for (auto& [label, c] : centroids) {
    for (double& v : c.first) v /= c.second;
  }
  r.classes = static_cast<int>(centroids.size());
  for (size_t i = 0; i < test.features.size(); ++i) {
    if (!centroids.contains(test.labels[i])) r.test_unknown_class++;
    double best = std::numeric_limits<double>::max();
    const std::string* best_label = nullptr;
    for (const auto& [label, c] : centroids) {
      double d = 0;
      for (int k = 0; k < D; ++k) {
        const double x = (test.features[i][k] - mean[k]) / sd[k] - c.first[k];
        d += x * x;
      }
      if (d < best) {
        best = d;
        best_label = &label;
      }
    }
    if (best_label != nullptr && *best_label == test.labels[i]) r.correct++;
  }
  return r;
}

}  // namespace embert::render_checks
