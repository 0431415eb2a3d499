// Replays recorded episodes (`embert-sim datagen` shards, docs/training.md "Format
// embert-datagen-1") through the same model folder loaded twice in this process, fp32 and
// weights = int8, step by step on the same panoramas. After each step the int8 session is told
// the fp32 session's action and instruction (SetPrevious, SetInstruction), so both read the same
// history; what differs is only the arithmetic. Counts how often int8 chooses what fp32 chose.
// --second fp32-generic compares fp32 with fp32 on the generic kernel instead: float rounding
// alone, the floor any change of arithmetic meets on near ties.
//   embert_model_agreement --model DIR --shards DIR [--second int8|fp32-generic] [--trajectories N]
//                          [--threads T] [--json FILE]
// A model whose visual_feature_dim exceeds the shards' feature_dim reads the features
// zero-padded (the rest of the network at its own size); a smaller one is refused.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "nlohmann/json.hpp"

namespace embert::model {
namespace {

using nlohmann::json;

// one shard's tensors, as floats
struct Shard {
  std::unique_ptr<SafetensorsFile> file;
  std::vector<float> traj_steps, step_dets, view_counts, yaw, horizon, features, box;
  json trajectories;
  int feature_dim = 0;
};

bool ReadShard(const std::string& path, Shard* s) {
  auto f = SafetensorsFile::Open(path);
  if (!f.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(f.status().message()).c_str());
    return false;
  }
  s->file = std::move(*f);
  const std::pair<const char*, std::vector<float>*> want[] = {{"traj_steps", &s->traj_steps},
                                                              {"step_dets", &s->step_dets},
                                                              {"step_view_counts", &s->view_counts},
                                                              {"step_agent_yaw_deg", &s->yaw},
                                                              {"step_horizon_deg", &s->horizon},
                                                              {"det_features", &s->features},
                                                              {"det_box", &s->box}};
  for (const auto& [name, out] : want) {
    auto v = s->file->ReadFloat(name);
    if (!v.ok()) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(v.status().message()).c_str());
      return false;
    }
    *out = std::move(*v);
  }
  s->feature_dim = static_cast<int>(s->file->Find("det_features")->shape[1]);
  s->trajectories = json::parse(s->file->metadata().at("trajectories"));
  return true;
}

// step t of a shard as the model reads it: wire boxes (x2, y2 one past the inclusive pixels),
// features zero-padded to the model's visual_feature_dim
struct Panorama {
  std::vector<float> features;
  std::vector<DetectionInput> dets[kNumViews];
  StepInput in;

  void Fill(const Shard& s, int t, const ModelConfig& c) {
    const int d0 = static_cast<int>(s.step_dets[static_cast<size_t>(t)]);
    const int dv = c.visual_feature_dim;
    int d = d0, total = 0;
    for (int v = 0; v < kNumViews; ++v)
      total += static_cast<int>(s.view_counts[static_cast<size_t>(4 * t + v)]);
    features.assign(static_cast<size_t>(total) * dv, 0.0f);
    for (int v = 0; v < kNumViews; ++v) {
      const int count = static_cast<int>(s.view_counts[static_cast<size_t>(4 * t + v)]);
      dets[v].clear();
      for (int i = 0; i < count; ++i, ++d) {
        float* f = features.data() + static_cast<size_t>(d - d0) * dv;
        std::memcpy(f, s.features.data() + static_cast<size_t>(d) * s.feature_dim,
                    sizeof(float) * s.feature_dim);
        const float* b = s.box.data() + static_cast<size_t>(d) * 4;
        if (i < c.objects_per_view[static_cast<size_t>(v)])
          dets[v].push_back({b[0], b[1], b[2] + 1, b[3] + 1, 1.0f, f});
      }
      in.views[static_cast<size_t>(v)].detections = dets[v];
    }
    in.agent_yaw_deg = s.yaw[static_cast<size_t>(t)];
    in.camera_horizon_deg = s.horizon[static_cast<size_t>(t)];
  }
};

// a lead in logits small enough to call a near tie
constexpr double kNearTie = 0.01;

struct Counts {
  long steps = 0, same_action = 0;
  long interaction_steps = 0, same_object_on_interaction = 0;  // fp32 chose an interaction
  long object_steps = 0, same_object = 0;                      // fp32 had a front-view candidate
  long nav_steps = 0, same_nav = 0;
  long advanced_differs = 0;  // the next-instruction decision
  double max_action_logit_diff = 0;
  long near_ties = 0;         // steps whose first fp32 action wins by less than kNearTie
  long object_near_ties = 0;  // steps whose first front-view object wins by less than kNearTie
  long decided_steps = 0, same_decided_action = 0;         // fp32's first action leads by kNearTie or more
  long decided_object_steps = 0, same_decided_object = 0;  // fp32's first front-view object does
  std::vector<double> object_leads;  // the first front-view object's lead, every step with two
  std::vector<double> flip_margins;  // the first fp32 action's lead where the second chose another
  int trajectories = 0, skipped = 0;
};

bool Same(const ObjectChoice& a, const ObjectChoice& b) { return a.view == b.view && a.index == b.index; }

// the gap between the two largest logits
double Margin(const std::vector<float>& logits) {
  float first = -INFINITY, second = -INFINITY;
  for (float l : logits) {
    if (l > first) {
      second = first;
      first = l;
    } else if (l > second) {
      second = l;
    }
  }
  return static_cast<double>(first) - second;
}

void Compare(const ModelConfig& c, const StepOutput& a, const StepOutput& b, Counts* n) {
  ++n->steps;
  const double margin = Margin(a.action_logits);
  n->near_ties += margin < kNearTie;
  if (margin >= kNearTie) {
    ++n->decided_steps;
    n->same_decided_action += a.action == b.action;
  }
  if (a.action != b.action) n->flip_margins.push_back(margin);
  n->same_action += a.action == b.action;
  if (a.object.view >= 0) {
    const int front = c.objects_per_view[0];
    const std::vector<float> front_logits(a.object_logits.begin(), a.object_logits.begin() + front);
    const double lead = Margin(front_logits);
    if (std::isfinite(lead)) {
      n->object_leads.push_back(lead);
      n->object_near_ties += lead < kNearTie;
      if (lead >= kNearTie) {
        ++n->decided_object_steps;
        n->same_decided_object += Same(a.object, b.object);
      }
    }
    ++n->object_steps;
    n->same_object += Same(a.object, b.object);
    const std::string& name = c.actions[static_cast<size_t>(a.action)];
    if (name.size() > 6 && name.compare(name.size() - 6, 6, "Object") == 0) {
      ++n->interaction_steps;
      n->same_object_on_interaction += Same(a.object, b.object);
    }
  }
  if (a.navigation_target.view >= 0) {
    ++n->nav_steps;
    n->same_nav += Same(a.navigation_target, b.navigation_target);
  }
  n->advanced_differs += a.advanced != b.advanced;
  for (size_t i = 0; i < a.action_logits.size(); ++i) {
    n->max_action_logit_diff = std::max(
        n->max_action_logit_diff, std::fabs(static_cast<double>(a.action_logits[i]) - b.action_logits[i]));
  }
}

// the model that runs beside fp32: int8, or (generic) fp32 again on the generic kernel, whose
// float rounding alone differs: the floor of what any change of arithmetic gives
struct Second {
  const Model* model;
  bool generic;
  absl::Status Step(Session& s, const StepInput& in, StepOutput* out) const {
    if (!generic) return model->Step(s, in, out);
    const GemmKernel saved = ActiveGemmKernel();
    (void)SetGemmKernel(GemmKernel::kGeneric);
    const absl::Status st = model->Step(s, in, out);
    (void)SetGemmKernel(saved);
    return st;
  }
};

// every trajectory of a shard (up to `limit` in all), its first annotation
void ReplayShard(const Shard& s, const Model& fp32, const Second& second, int limit, Counts* n) {
  const Model& int8 = *second.model;
  const ModelConfig& c = fp32.config();
  Panorama p;
  StepOutput oa, ob;
  for (size_t i = 0; i + 1 < s.traj_steps.size() && n->trajectories < limit; ++i) {
    const json& ann = s.trajectories[i]["annotations"][0];
    const std::vector<std::string> ins = ann["instructions"].get<std::vector<std::string>>();
    auto a = fp32.NewSession(ann["goal"].get<std::string>(), ins);
    auto b = int8.NewSession(ann["goal"].get<std::string>(), ins);
    if (!a.ok() || !b.ok()) {
      ++n->skipped;  // text longer than the model's max_text_length
      continue;
    }
    ++n->trajectories;
    for (int t = static_cast<int>(s.traj_steps[i]); t < static_cast<int>(s.traj_steps[i + 1]); ++t) {
      p.Fill(s, t, c);
      if (!fp32.Step(*a, p.in, &oa).ok() || !second.Step(*b, p.in, &ob).ok()) {
        std::fprintf(stderr, "step %d of trajectory %zu failed\n", t, i);
        std::exit(1);
      }
      Compare(c, oa, ob, n);
      (void)int8.SetPrevious(*b, oa.action);
      (void)int8.SetInstruction(*b, a->instruction_index());
    }
  }
}

json Report(const Counts& n, const std::string& model, const std::string& shards, const std::string& second) {
  auto share = [](long a, long b) { return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : 0.0; };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  return {{"model", model},
          {"second", second},
          {"shards", shards},
          {"trajectories", n.trajectories},
          {"skipped_trajectories", n.skipped},
          {"steps", n.steps},
          {"action_agreement", share(n.same_action, n.steps)},
          {"object_agreement", share(n.same_object, n.object_steps)},
          {"object_steps", n.object_steps},
          {"interaction_object_agreement", share(n.same_object_on_interaction, n.interaction_steps)},
          {"interaction_steps", n.interaction_steps},
          {"navigation_target_agreement", share(n.same_nav, n.nav_steps)},
          {"navigation_steps", n.nav_steps},
          {"advanced_differs", n.advanced_differs},
          {"max_action_logit_diff", n.max_action_logit_diff},
          {"near_tie_steps", n.near_ties},
          {"action_flips", n.flip_margins.size()},
          {"action_flip_median_margin", median(n.flip_margins)},
          {"object_near_tie_steps", n.object_near_ties},
          {"decided_action_agreement", share(n.same_decided_action, n.decided_steps)},
          {"decided_object_agreement", share(n.same_decided_object, n.decided_object_steps)},
          {"decided_object_steps", n.decided_object_steps},
          {"object_median_lead", median(n.object_leads)}};
}

int Main(int argc, char** argv) {
  std::string model_dir, shard_dir, json_path, second = "int8";
  int limit = 1 << 30, threads = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--model")
      model_dir = argv[i + 1];
    else if (k == "--shards")
      shard_dir = argv[i + 1];
    else if (k == "--trajectories")
      limit = std::atoi(argv[i + 1]);
    else if (k == "--threads")
      threads = std::atoi(argv[i + 1]);
    else if (k == "--json")
      json_path = argv[i + 1];
    else if (k == "--second")
      second = argv[i + 1];
  }
  if (model_dir.empty() || shard_dir.empty() || (second != "int8" && second != "fp32-generic")) {
    std::fprintf(
        stderr,
        "usage: %s --model DIR --shards DIR [--second int8|fp32-generic] [--trajectories N] [--threads T] "
        "[--json FILE]\n",
        argv[0]);
    return 2;
  }
  SetModelThreads(threads);
  auto fp32 = Model::Load(model_dir);
  auto int8 = Model::Load(model_dir, LoadOptions{second == "int8" ? WeightMode::kInt8 : WeightMode::kFp32});
  if (!fp32.ok() || !int8.ok()) {
    std::fprintf(stderr, "%s\n", std::string((fp32.ok() ? int8.status() : fp32.status()).message()).c_str());
    return 1;
  }
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator(shard_dir)) {
    if (e.path().extension() == ".safetensors") paths.push_back(e.path().string());
  }
  std::sort(paths.begin(), paths.end());
  Counts n;
  for (const std::string& path : paths) {
    if (n.trajectories >= limit) break;
    Shard s;
    if (!ReadShard(path, &s)) return 1;
    if (s.feature_dim > (*fp32)->config().visual_feature_dim) {
      std::fprintf(stderr, "%s: feature_dim %d exceeds the model's visual_feature_dim %d\n", path.c_str(),
                   s.feature_dim, (*fp32)->config().visual_feature_dim);
      return 1;
    }
    ReplayShard(s, **fp32, Second{int8->get(), second != "int8"}, limit, &n);
  }
  const json j = Report(n, model_dir, shard_dir, second);
  std::printf("%s\n", j.dump(2).c_str());
  if (!json_path.empty()) std::ofstream(json_path) << j.dump(2) << "\n";
  return 0;
}

}  // namespace
}  // namespace embert::model

int main(int argc, char** argv) { return embert::model::Main(argc, argv); }
