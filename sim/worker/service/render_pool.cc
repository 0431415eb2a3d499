#include "service/render_pool.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"

namespace embert::sim_worker {

absl::StatusOr<std::unique_ptr<RenderPool>> RenderPool::Start(int threads,
                                                              const sim::render::RendererOptions& options) {
  if (threads < 1 || threads > 64) {
    return absl::InvalidArgumentError(absl::StrCat("render_threads = ", threads, " is outside [1, 64]"));
  }
  std::unique_ptr<RenderPool> pool(new RenderPool());
  std::vector<absl::Status> started(static_cast<size_t>(threads));
  std::vector<absl::Notification> ready(static_cast<size_t>(threads));
  for (int i = 0; i < threads; ++i) {
    pool->slots_.push_back(std::make_unique<RenderSlot>());
    pool->slots_.back()->index = i;
  }
  for (int i = 0; i < threads; ++i) {
    RenderSlot* slot = pool->slots_[static_cast<size_t>(i)].get();
    absl::Status* status = &started[static_cast<size_t>(i)];
    absl::Notification* done = &ready[static_cast<size_t>(i)];
    RenderPool* raw = pool.get();
    pool->threads_.emplace_back([raw, slot, status, done, &options] {
      // the context must be created on the thread that renders with it
      auto renderer = sim::render::Renderer::Create(options);
      if (renderer.ok()) {
        slot->renderer = std::move(*renderer);
        slot->perception = std::make_unique<sim::render::Perception>();
      } else {
        *status = renderer.status();
      }
      done->Notify();
      if (slot->renderer != nullptr) raw->Loop(slot);
    });
  }
  for (auto& n : ready) n.WaitForNotification();
  for (int i = 0; i < threads; ++i) {
    if (!started[static_cast<size_t>(i)].ok()) {
      pool->Stop();
      return absl::Status(
          started[static_cast<size_t>(i)].code(),
          absl::StrCat("render thread ", i, ": ", std::string(started[static_cast<size_t>(i)].message())));
    }
  }
  const auto& ctx = pool->slots_[0]->renderer->context();
  pool->description_ = absl::StrCat(ctx.platform_name(), " ", ctx.gl_renderer());
  return pool;
}

RenderPool::~RenderPool() { Stop(); }

bool RenderPool::Submit(Job job) {
  absl::MutexLock l(&mu_);
  if (stopping_) return false;
  jobs_.push_back(std::move(job));
  cv_.Signal();
  return true;
}

int RenderPool::queued() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(jobs_.size());
}

void RenderPool::Stop() {
  {
    absl::MutexLock l(&mu_);
    stopping_ = true;
    cv_.SignalAll();
  }
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void RenderPool::Loop(RenderSlot* slot) {
  for (;;) {
    Job job;
    {
      absl::MutexLock l(&mu_);
      while (!stopping_ && jobs_.empty()) cv_.Wait(&mu_);
      if (jobs_.empty()) return;  // stopping and drained
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job(*slot);
  }
}

}  // namespace embert::sim_worker
