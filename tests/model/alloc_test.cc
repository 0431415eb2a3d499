// Proves that Model::Step does not touch the heap once warmed up: every
// allocation function of this binary is replaced by a counting one.
#include <dlfcn.h>
#include <malloc.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "nlohmann/json.hpp"
#include "parity_episode.h"

// glibc's own allocator entry points, under the counting wrappers below
// NOLINTBEGIN(bugprone-reserved-identifier)
extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);
extern "C" void* __libc_memalign(size_t, size_t);
extern "C" void __libc_free(void*);
// NOLINTEND(bugprone-reserved-identifier)

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
bool g_abort = false;  // EMBERT_ALLOC_ABORT=1: abort at the first counted allocation (for a debugger)
void Count() {
  if (!g_counting.load(std::memory_order_relaxed)) return;
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (g_abort) std::abort();
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  Count();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  Count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  Count();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
int posix_memalign(void** out, size_t align, size_t n) {
  Count();
  *out = __libc_memalign(align, n);
  return *out ? 0 : ENOMEM;
}
void* aligned_alloc(size_t align, size_t n) {
  Count();
  return __libc_memalign(align, n);
}
void* memalign(size_t align, size_t n) {
  Count();
  return __libc_memalign(align, n);
}
}

void* operator new(size_t n) {
  Count();
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) { return operator new(n); }
void* operator new(size_t n, std::align_val_t a) {
  Count();
  if (void* p = __libc_memalign(static_cast<size_t>(a), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }

namespace embert::model {
namespace {

// the parity episode of $dir_var (int8: the one chosen for the int8 model, whose
// instruction changes are known under int8)
void CheckNoAllocation(int threads, const char* dir_var = "EMBERT_PARITY_DIR",
                       WeightMode weights = WeightMode::kFp32) {
  const char* dir = std::getenv(dir_var);
  ASSERT_NE(dir, nullptr) << dir_var << " is not set";
  SetModelThreads(threads);
  g_abort = std::getenv("EMBERT_ALLOC_ABORT") != nullptr;
  auto m = Model::Load(std::string(dir) + "/model", LoadOptions{weights});
  ASSERT_TRUE(m.ok()) << m.status();
  auto episode = SafetensorsFile::Open(std::string(dir) + "/episode.safetensors");
  ASSERT_TRUE(episode.ok()) << episode.status();
  const Model& model = **m;
  const ModelConfig& c = model.config();
  const auto& meta = (*episode)->metadata();
  std::vector<std::string> instructions;
  for (const auto& s : nlohmann::json::parse(meta.at("instructions"))) instructions.push_back(s);
  const int steps = std::stoi(meta.at("steps"));
  std::vector<ParityStepInput> inputs(static_cast<size_t>(steps));
  for (int t = 0; t < steps; ++t) ASSERT_TRUE(ReadParityStep(**episode, c, t, &inputs[t]).ok());

  // a: the episode (with its instruction changes); b: recoveries; c, d: batched steps
  std::vector<Session> s;
  for (int i = 0; i < 4; ++i) {
    auto n = model.NewSession(meta.at("goal"), instructions);
    ASSERT_TRUE(n.ok());
    s.push_back(std::move(*n));
  }
  StepOutput out, revised;
  std::vector<StepOutput> batch_out(2);
  Session* pair[2] = {&s[2], &s[3]};
  StepInput batch_in[2];
  // warm-up: one step of each kind
  ASSERT_TRUE(model.Step(s[0], inputs[0].in, &out).ok());
  ASSERT_TRUE(model.Step(s[1], inputs[0].in, &revised).ok());
  ASSERT_TRUE(model.SetPrevious(s[1], 0).ok());  // a policy's revision
  batch_in[0] = inputs[0].in, batch_in[1] = inputs[1].in;
  absl::Status batch_status[2];
  ASSERT_TRUE(model.StepBatch(pair, batch_in, batch_out, batch_status).ok());

  int changes = 0;
  bool ok = true;
  g_allocations = 0;
  g_counting = true;
  for (int t = 1; t < steps && ok; ++t) {
    ok = model.Step(s[0], inputs[t].in, &out).ok();
    changes += out.advanced;
    ok = ok && model.Step(s[1], inputs[(t + 3) % steps].in, &revised).ok();
    ok = ok && model.SetPrevious(s[1], t % model.config().num_actions()).ok();
    batch_in[0] = inputs[t].in, batch_in[1] = inputs[(t + 5) % steps].in;
    ok = ok && model.StepBatch(pair, batch_in, batch_out, batch_status).ok() && batch_status[0].ok() &&
         batch_status[1].ok();
  }
  g_counting = false;
  ASSERT_TRUE(ok);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations in " << steps - 1 << " warmed-up steps at "
                                     << threads << " threads";
  EXPECT_GE(changes, 2) << "the episode should change instruction (re-running the language pass)";
  std::printf("[alloc] weights=%s threads=%d steps=%d instruction changes=%d allocations=%ld\n",
              WeightModeName(weights), threads, steps - 1, changes, g_allocations.load());
}

TEST(StepAllocationTest, NoHeapAllocationAfterWarmUpOneThread) { CheckNoAllocation(1); }
TEST(StepAllocationTest, NoHeapAllocationAfterWarmUpTwoThreads) { CheckNoAllocation(2); }
TEST(StepAllocationTest, Int8NoHeapAllocationAfterWarmUpOneThread) {
  CheckNoAllocation(1, "EMBERT_PARITY_INT8_DIR", WeightMode::kInt8);
}
TEST(StepAllocationTest, Int8NoHeapAllocationAfterWarmUpTwoThreads) {
  CheckNoAllocation(2, "EMBERT_PARITY_INT8_DIR", WeightMode::kInt8);
}

// the server frees the step buffers when its last session closes: the next step
// builds them again and computes the same thing
TEST(StepAllocationTest, ReleaseScratchFreesTheBuffersAndTheNextStepIsTheSame) {
  const char* dir = std::getenv("EMBERT_PARITY_DIR");
  ASSERT_NE(dir, nullptr) << "EMBERT_PARITY_DIR is not set";
  SetModelThreads(1);
  auto m = Model::Load(std::string(dir) + "/model");
  ASSERT_TRUE(m.ok()) << m.status();
  auto episode = SafetensorsFile::Open(std::string(dir) + "/episode.safetensors");
  ASSERT_TRUE(episode.ok()) << episode.status();
  const Model& model = **m;
  const auto& meta = (*episode)->metadata();
  std::vector<std::string> instructions;
  for (const auto& s : nlohmann::json::parse(meta.at("instructions"))) instructions.push_back(s);
  ParityStepInput first, second;
  ASSERT_TRUE(ReadParityStep(**episode, model.config(), 0, &first).ok());
  ASSERT_TRUE(ReadParityStep(**episode, model.config(), 1, &second).ok());
  auto a = model.NewSession(meta.at("goal"), instructions);
  auto b = model.NewSession(meta.at("goal"), instructions);
  ASSERT_TRUE(a.ok() && b.ok());
  StepOutput out_a, out_b;
  ASSERT_TRUE(model.Step(*a, first.in, &out_a).ok());
  ASSERT_TRUE(model.Step(*b, first.in, &out_b).ok());
  ASSERT_TRUE(model.Step(*a, second.in, &out_a).ok());
  EXPECT_EQ(model.scratch_buffers(), 1);

  model.ReleaseScratch();
  EXPECT_EQ(model.scratch_buffers(), 0);
  g_allocations = 0;
  g_counting = true;
  const bool ok = model.Step(*b, second.in, &out_b).ok();
  g_counting = false;
  ASSERT_TRUE(ok);
  EXPECT_GT(g_allocations.load(), 0) << "the step should have built its buffers again";
  EXPECT_EQ(model.scratch_buffers(), 1);
  EXPECT_EQ(out_a.action_logits, out_b.action_logits);
  EXPECT_EQ(out_a.object_logits, out_b.object_logits);
  EXPECT_EQ(out_a.state, out_b.state);
}

TEST(StepAllocationTest, CounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  auto* v = new std::vector<float>(100);
  void* p = std::malloc(10);
  g_counting = false;
  delete v;
  std::free(p);
  EXPECT_EQ(g_allocations.load(), 3);
}

}  // namespace
}  // namespace embert::model
