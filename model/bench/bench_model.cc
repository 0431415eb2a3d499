// Times the model on a model folder: the step with the language pass cached (fp32,
// and int8: the folder loaded with weights = int8), the language pass alone,
// StepBatch at 1/4/8 sessions, a plain sustained Eigen GEMM for this machine beside
// the same product on the model's own packed-weight kernel (sgemm.h) and its int8
// kernel (qgemm.h), and all three on the step's main product shapes.
// scripts/bench-model runs it beside the PyTorch reference (train/embert/bench.py),
// same inputs.
//   embert_model_bench --model DIR [--threads N] [--steps K] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "embert/model/model.h"
#include "embert/model/tokenizer.h"
#include "gemm.h"
#include "nlohmann/json.hpp"
#include "qgemm.h"
#include "sgemm.h"

namespace embert::model {
namespace {

using Clock = std::chrono::steady_clock;

// the benchmark episode text, shared with train/embert/bench.py
const char kGoal[] = "Put a clean apple in the fridge.";
const char kInstruction[] = "Turn left, walk to the sink, pick up the apple and rinse it in the basin.";

struct Inputs {
  std::vector<float> features;
  std::vector<DetectionInput> dets[kNumViews];
  StepInput in;
};

// every slot filled; values and boxes follow the formula bench.py uses
void MakeInputs(const ModelConfig& c, Inputs* x) {
  const size_t n = static_cast<size_t>(c.total_objects());
  x->features.resize(n * c.visual_feature_dim);
  for (size_t i = 0; i < x->features.size(); ++i)
    x->features[i] = static_cast<float>((i * 7919) % 101) / 50.0f;
  int slot = 0;
  for (int v = 0; v < kNumViews; ++v) {
    x->dets[v].clear();
    for (int i = 0; i < c.objects_per_view[v]; ++i) {
      const int s = slot + i;
      DetectionInput d;
      d.x1 = static_cast<float>((s * 37) % 200), d.y1 = static_cast<float>((s * 53) % 200);
      d.x2 = d.x1 + 20 + (s % 7) * 10, d.y2 = d.y1 + 15 + (s % 5) * 12;
      d.score = 0.9f;
      d.features = x->features.data() + static_cast<size_t>(s) * c.visual_feature_dim;
      x->dets[v].push_back(d);
    }
    x->in.views[v].detections = x->dets[v];
    slot += c.objects_per_view[v];
  }
  x->in.agent_yaw_deg = 90;
  x->in.camera_horizon_deg = 30;
}

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// median of k timings of f()
template <typename F>
double MedianMs(int k, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < k; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(Ms(a, Clock::now()));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// FLOPs of one step with the language pass cached (matrix products only)
double StepGflop(const ModelConfig& c, int text_rows) {
  const double h = c.hidden_size, r = 1 + c.total_objects(), n = c.total_objects(), t = text_rows;
  const double layer = 2 * r * h * h * 2 /*q, o*/ + 2 * (r + t) * h * h * 2 /*k, v*/ +
                       2 * r * h * c.intermediate_size * 2 /*ffn*/ + 2 * r * (r + t) * h * 2 /*attention*/;
  const double objects = 2 * n * (c.object_feature_dim() * c.img_projection_dim + c.img_projection_dim * h);
  const double hd = c.decoder_heads * c.decoder_head_dim;
  const double decoder = c.decoder_layers * (2 * h * 3 * hd + 2 * hd * h + 4 * h * c.decoder_inner_size +
                                             4.0 * c.decoder_mem_len * hd);
  const double heads =
      2 * n * h * h * (c.has_receptacle_scorer ? 2 : 1) + 2 * 3 * h * h + 2 * h * c.num_actions();
  return (c.num_hidden_layers * layer + objects + decoder + heads) / 1e9;
}

double GemmGflops(int threads) {
  // a plain sustained product: 1024^3 fp32 with Eigen's own threading
  Eigen::setNbThreads(threads);
  const int n = 1024;
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  c.noalias() = a * b;
  const double ms = MedianMs(7, [&] { c.noalias() = a * b; });
  Eigen::setNbThreads(1);
  return 2.0 * n * n * n / (ms * 1e6);
}

// the best of k timings of f()
template <typename F>
double BestMs(int k, F&& f) {
  double best = 1e300;
  for (int i = 0; i < k; ++i) {
    const auto a = Clock::now();
    f();
    best = std::min(best, Ms(a, Clock::now()));
  }
  return best;
}

// Y[rows, out] = X[rows, in] * W^T in GFLOP/s, best of several runs (the machine may be
// shared): Eigen's own product (operands re-packed per call, as in GemmGflops) and Linear
// on a weight packed once (the model's kernel), each at `threads` threads.
struct ShapeRate {
  double eigen, sgemm, int8;
};
ShapeRate ShapeGflops(int rows, int in, int out, int threads) {
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMajor x = RowMajor::Random(rows, in), w = RowMajor::Random(out, in);
  RowMajor y(rows, out);
  const double gflop = 2.0 * rows * in * out / 1e9;
  const int reps = std::max(5, static_cast<int>(2.0 / gflop));  // about 2 GFLOP of work per kernel
  Eigen::setNbThreads(threads);
  y.noalias() = x * w.transpose();
  const double eigen_ms = BestMs(reps, [&] { y.noalias() = x * w.transpose(); });
  Eigen::setNbThreads(1);
  const PackedWeight p = PackedWeight::Pack(w.data(), out, in);
  GemmContext ctx;
  ReserveLinear(rows, p, &ctx);
  Linear(rows, x.data(), in, p, nullptr, y.data(), out, &ctx);
  const double sgemm_ms = BestMs(reps, [&] { Linear(rows, x.data(), in, p, nullptr, y.data(), out, &ctx); });
  // the same weight quantised (qgemm.h): GOP/s of the int8 Linear, activations quantised per call
  std::vector<int8_t> codes(static_cast<size_t>(out) * in);
  std::vector<float> scales(static_cast<size_t>(out));
  QuantizeWeightRows(w.data(), out, in, codes.data(), scales.data());
  const PackedWeight q = PackedWeight::PackInt8Stacked({codes.data()}, {scales.data()}, {out}, in);
  ReserveLinear(rows, q, &ctx);
  Linear(rows, x.data(), in, q, nullptr, y.data(), out, &ctx);
  const double int8_ms = BestMs(reps, [&] { Linear(rows, x.data(), in, q, nullptr, y.data(), out, &ctx); });
  return {gflop / (eigen_ms / 1000.0), gflop / (sgemm_ms / 1000.0), gflop / (int8_ms / 1000.0)};
}

// median ms of one step with the language pass cached
double StepMs(const Model& model, const Inputs& x, int steps) {
  auto session = model.NewSession(kGoal, {kInstruction});
  StepOutput out;
  (void)model.Step(*session, x.in, &out);  // warm-up, language pass
  (void)model.Step(*session, x.in, &out);
  return MedianMs(steps, [&] { (void)model.Step(*session, x.in, &out); });
}

struct BenchArgs {
  std::string dir, json_path;
  int threads = 1, steps = 20;
};

BenchArgs ParseArgs(int argc, char** argv) {
  BenchArgs a;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--model"))
      a.dir = argv[i + 1];
    else if (!std::strcmp(argv[i], "--threads"))
      a.threads = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--steps"))
      a.steps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--json"))
      a.json_path = argv[i + 1];
  }
  return a;
}

// StepBatch's sessions per second at 1, 4 and 8 sessions, by batch size
nlohmann::json BatchRates(const Model& model, const Inputs& x, int steps) {
  nlohmann::json batch;
  for (int b : {1, 4, 8}) {
    std::vector<Session> ss;
    std::vector<Session*> ptrs;
    ss.reserve(static_cast<size_t>(b));
    ptrs.reserve(static_cast<size_t>(b));
    for (int i = 0; i < b; ++i) ss.push_back(std::move(*model.NewSession(kGoal, {kInstruction})));
    for (Session& s : ss) ptrs.push_back(&s);
    std::vector<StepInput> ins(b, x.in);
    std::vector<StepOutput> outs(b);
    std::vector<absl::Status> statuses(b);
    (void)model.StepBatch(ptrs, ins, outs, statuses);
    const double ms =
        MedianMs(std::max(3, steps / b), [&] { (void)model.StepBatch(ptrs, ins, outs, statuses); });
    batch[std::to_string(b)] = b * 1000.0 / ms;
  }
  return batch;
}

// the three kernels' rates on the step's main product shapes
nlohmann::json StepShapeRates(const ModelConfig& c, int threads) {
  nlohmann::json shapes = nlohmann::json::array();
  const int h = c.hidden_size, rows = 1 + c.total_objects();
  for (const auto& [in, out] : {std::pair{h, h}, std::pair{h, c.intermediate_size},
                                std::pair{c.intermediate_size, h}, std::pair{h, 3 * h}}) {
    const ShapeRate r = ShapeGflops(rows, in, out, threads);
    shapes.push_back({{"rows", rows},
                      {"in", in},
                      {"out", out},
                      {"eigen_gflops", r.eigen},
                      {"sgemm_gflops", r.sgemm},
                      {"int8_gops", r.int8}});
  }
  return shapes;
}

// the products' rates against the step's: the machine's GEMM, the model's kernel on the same
// 1024^3 product and on the step's shapes, and the share of each the step reaches
nlohmann::json GemmFigures(const Model& model, const std::string& dir, int threads, double step_ms) {
  const ModelConfig& c = model.config();
  auto tok = Tokenizer::FromVocabFile(dir + "/vocab.txt");
  const int text_rows =
      static_cast<int>(tok->EncodePair(kGoal, kInstruction, c.max_text_length).ids.size()) - 1;
  const double gflop = StepGflop(c, text_rows);
  const double gemm = GemmGflops(threads);
  const double fraction = gflop / (step_ms / 1000.0) / gemm;
  // the same 1024^3 product on the model's kernel
  const double sgemm = ShapeGflops(1024, 1024, 1024, threads).sgemm;
  nlohmann::json shapes = StepShapeRates(c, threads);
  return {{"gemm_gflops", gemm},
          {"sgemm_gflops", sgemm},
          {"sgemm_kernel", GemmKernelName(ActiveGemmKernel())},
          {"shapes", shapes},
          {"step_gflop", gflop},
          {"step_gemm_fraction", fraction},
          {"step_sgemm_fraction", gflop / (step_ms / 1000.0) / sgemm},
          {"text_tokens", text_rows + 1}};
}

int Main(int argc, char** argv) {
  const BenchArgs a = ParseArgs(argc, argv);
  if (a.dir.empty()) {
    std::fprintf(stderr, "usage: %s --model DIR [--threads N] [--steps K] [--json FILE]\n", argv[0]);
    return 2;
  }
  SetModelThreads(a.threads);
  auto loaded = Model::Load(a.dir);
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", std::string(loaded.status().message()).c_str());
    return 1;
  }
  const Model& model = **loaded;
  Inputs x;
  MakeInputs(model.config(), &x);

  auto session = model.NewSession(kGoal, {kInstruction});
  StepOutput out;
  (void)model.Step(*session, x.in, &out);
  const double step_ms = StepMs(model, x, a.steps);
  double int8_ms = 0;
  {
    auto int8 = Model::Load(a.dir, LoadOptions{WeightMode::kInt8});
    if (!int8.ok()) {
      std::fprintf(stderr, "%s\n", std::string(int8.status().message()).c_str());
      return 1;
    }
    int8_ms = StepMs(**int8, x, a.steps);
  }
  const double language_ms = MedianMs(std::max(3, a.steps / 4), [&] {
    auto s = model.NewSession(kGoal, {kInstruction});
    (void)model.Prefill(*s);
  });
  nlohmann::json j = {{"threads", a.threads},
                      {"cpp_step_ms", step_ms},
                      {"int8_step_ms", int8_ms},
                      {"int8_kernel", Int8KernelName(Int8KernelFor(ActiveGemmKernel()))},
                      {"language_pass_ms", language_ms},
                      {"batch_steps_per_s", BatchRates(model, x, a.steps)},
                      {"session_state_bytes", session->bytes()},
                      {"weight_dtype", model.weight_dtype()}};
  j.update(GemmFigures(model, a.dir, a.threads, step_ms));
  std::printf("%s\n", j.dump().c_str());
  if (!a.json_path.empty()) std::ofstream(a.json_path) << j.dump(2) << "\n";
  return 0;
}

}  // namespace
}  // namespace embert::model

int main(int argc, char** argv) {
  try {
    return embert::model::Main(argc, argv);
  } catch (const std::exception& e) {  // e.g. a --json file that cannot be written
    std::fprintf(stderr, "embert_model_bench: %s\n", e.what());
    return 1;
  }
}
