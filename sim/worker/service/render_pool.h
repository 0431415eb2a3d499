// A fixed pool of render threads. EGL contexts are current on one thread, so
// each thread owns its Renderer and Perception (a "slot") and runs the jobs
// handed to it; --render-threads sets the pool size.
#ifndef EMBERT_SIM_WORKER_SERVICE_RENDER_POOL_H_
#define EMBERT_SIM_WORKER_SERVICE_RENDER_POOL_H_

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "embert/sim/render/panorama.h"
#include "embert/sim/render/perception.h"
#include "embert/sim/render/renderer.h"

namespace embert::sim_worker {

// What a render thread owns; jobs use it and its scratch buffers freely.
struct RenderSlot {
  std::unique_ptr<sim::render::Renderer> renderer;
  std::unique_ptr<sim::render::Perception> perception;
  sim::render::RenderScene scene;  // reused per observation
  int index = 0;
};

// Thread-safe.
class RenderPool {
 public:
  using Job = std::function<void(RenderSlot&)>;

  // Starts `threads` threads, each creating its renderer on itself; fails
  // (with the renderer's error: no EGL platform, missing assets) if any does.
  static absl::StatusOr<std::unique_ptr<RenderPool>> Start(int threads,
                                                           const sim::render::RendererOptions& options);
  ~RenderPool();  // Stop()

  // Queues `job`; it runs on the next free render thread. After Stop() the
  // job is dropped and false is returned.
  bool Submit(Job job);

  // Lets queued jobs finish, then joins the threads. Idempotent.
  void Stop();

  int threads() const { return static_cast<int>(threads_.size()); }
  // renderer description of slot 0 ("surfaceless llvmpipe (...)")
  const std::string& description() const { return description_; }
  int queued() const;

 private:
  RenderPool() = default;
  void Loop(RenderSlot* slot);

  std::vector<std::unique_ptr<RenderSlot>> slots_;
  std::vector<std::thread> threads_;
  std::string description_;
  mutable absl::Mutex mu_;
  absl::CondVar cv_;
  std::deque<Job> jobs_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_RENDER_POOL_H_
