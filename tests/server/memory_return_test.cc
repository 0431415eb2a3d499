// embertd gives memory back when sessions end: a fixed mmap threshold keeps
// large blocks (a session's decoder memory) out of the malloc arenas, the
// reaper frees the model's step buffers after the last session, even one that
// opened and closed between two of its ticks, and it trims what is freed
// after the sessions ended once no call is in flight.
#include <malloc.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/time/clock.h"
#include "embert/client/channel.h"
#include "embert/client/random_panorama.h"
#include "embert/model/model.h"
#include "embert/server/server.h"
#include "embert/v1/agent.grpc.pb.h"
#include "embertd_process.h"

namespace embert::server {
namespace {

// blocks of a session's decoder memory's size (~400 KB for embert-small)
constexpr size_t kBlock = 400 << 10;

// how many blocks malloc holds in mappings of their own
size_t MappedBlocks() { return mallinfo2().hblks; }

TEST(FixMmapThresholdTest, ABlockFreedAndAskedForAgainHasItsOwnMappingAgain) {
  ASSERT_EQ(::unsetenv("MALLOC_MMAP_THRESHOLD_"), 0);
  EXPECT_EQ(FixMmapThreshold(), 128 << 10);
  // glibc's sliding threshold would move above kBlock after this free, and
  // put the next such block in an arena
  void* first = std::malloc(kBlock);
  ASSERT_NE(first, nullptr);
  std::free(first);
  const size_t before = MappedBlocks();
  void* second = std::malloc(kBlock);
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(MappedBlocks(), before + 1);
  std::free(second);
  EXPECT_EQ(MappedBlocks(), before);
}

TEST(FixMmapThresholdTest, LeavesTheEnvironmentsThresholdAlone) {
  ASSERT_EQ(::setenv("MALLOC_MMAP_THRESHOLD_", "1048576", 1), 0);
  EXPECT_EQ(FixMmapThreshold(), 0);
  ASSERT_EQ(::unsetenv("MALLOC_MMAP_THRESHOLD_"), 0);
}

// opens a session, steps it once and closes it at once, well within a reaper tick
void ShortSession(v1::Agent::Stub& agent, const model::Model& model, const v1::ModelInfo& info) {
  v1::CreateSessionRequest create;
  create.set_goal("Put a clean apple in the fridge.");
  create.add_instructions("Walk to the sink.");
  v1::CreateSessionResponse session;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(agent.CreateSession(&ctx, create, &session).ok());
  }
  std::mt19937_64 rng(7);
  v1::StepRequest step;
  step.set_session_id(session.session_id());
  *step.mutable_panorama() = client::RandomPanorama(client::ShapeFromModelInfo(info), rng);
  v1::StepResponse response;
  {
    grpc::ClientContext ctx;
    grpc::Status s = agent.Step(&ctx, step, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  EXPECT_GE(model.scratch_buffers(), 1);  // the step left its buffers in the pool
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  v1::CloseSessionResponse closed;
  grpc::ClientContext ctx;
  ASSERT_TRUE(agent.CloseSession(&ctx, close, &closed).ok());
}

// a tiny model's embertd in this process, on a Unix socket
struct InProcessServer {
  std::unique_ptr<model::Model> model;
  std::unique_ptr<EmbertServer> server;
  std::string address;  // unix:PATH
};

void StartInProcessServer(const std::string& name, InProcessServer* out) {
  absl::StatusOr<std::string> dir = testing::RandomModelDir("tiny", 3);
  ASSERT_TRUE(dir.ok()) << dir.status();
  absl::StatusOr<std::unique_ptr<model::Model>> model = model::Model::Load(*dir);
  ASSERT_TRUE(model.ok()) << model.status();
  out->model = *std::move(model);
  ServerConfig config;
  config.model_dir = *dir;
  config.threads = 1;
  config.max_queue_delay_us = 0;
  out->address = "unix:" + testing::FreshDir(name) + "/embertd.sock";
  config.listen = {out->address};
  absl::StatusOr<std::unique_ptr<EmbertServer>> server = EmbertServer::Start(config, *out->model);
  ASSERT_TRUE(server.ok()) << server.status();
  out->server = *std::move(server);
}

TEST(ReturnFreedMemoryTest, ShortSessionsStillFreeTheStepBuffersAfterTheLastCloses) {
  InProcessServer s;
  ASSERT_NO_FATAL_FAILURE(StartInProcessServer("memory_return", &s));
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::MakeChannel(s.address);
  ASSERT_TRUE(channel.ok()) << channel.status();
  std::unique_ptr<v1::Agent::Stub> agent = v1::Agent::NewStub(*channel);
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(agent->GetModelInfo(&ctx, {}, &info).ok());
  }
  // a tick that happened to see one of them open is unlikely for all three
  for (int i = 0; i < 3; ++i) {
    ShortSession(*agent, *s.model, info);
    absl::Time deadline = absl::Now() + absl::Seconds(2);
    while (s.model->scratch_buffers() > 0 && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(10));
    EXPECT_EQ(s.model->scratch_buffers(), 0) << "session " << i;
  }
}

// how many of the whole pages inside the blocks are resident (a page no
// longer mapped is not)
int64_t ResidentPages(const std::vector<char*>& blocks, size_t block_size) {
  const auto page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  int64_t resident = 0;
  for (char* block : blocks) {
    char* p = block + (page - reinterpret_cast<uintptr_t>(block) % page) % page;
    for (; p + page <= block + block_size; p += page) {
      unsigned char v = 0;
      if (mincore(p, page, &v) == 0 && (v & 1) != 0) ++resident;
    }
  }
  return resident;
}

// what something other than a session frees (a client's connection, after
// its sessions closed) stays resident in malloc's arena until a trim
TEST(ReturnFreedMemoryTest, MemoryFreedWhileNoCallIsInFlightIsGivenBackWithoutASessionEnding) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "ASan replaces glibc's malloc, whose arenas this test is about";
#endif
  InProcessServer s;
  ASSERT_NO_FATAL_FAILURE(StartInProcessServer("memory_return_idle", &s));
  // 4 MiB in blocks below the mmap threshold, in this thread's arena; the
  // highest of them stays, so that the freed ones cannot join the arena's top
  // (free() gives a large top back by itself)
  constexpr size_t kArenaBlock = 64 << 10, kBlocks = 64;
  std::vector<char*> blocks;
  for (size_t i = 0; i <= kBlocks; ++i) {
    blocks.push_back(static_cast<char*>(std::malloc(kArenaBlock)));
    ASSERT_NE(blocks.back(), nullptr);
    std::memset(blocks.back(), 1, kArenaBlock);
  }
  std::iter_swap(std::max_element(blocks.begin(), blocks.end()), blocks.end() - 1);
  char* pin = blocks.back();
  blocks.pop_back();
  absl::SleepFor(absl::Milliseconds(600));  // two reaper ticks see them in use
  for (char* b : blocks) std::free(b);
  const int64_t freed_resident = ResidentPages(blocks, kArenaBlock);
  const auto page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  ASSERT_GT(freed_resident, static_cast<int64_t>(kBlocks * kArenaBlock / page / 2))
      << "free() gave them back itself";
  // no session ended; the reaper's next tick, with no call in flight, trims
  absl::Time deadline = absl::Now() + absl::Seconds(3);
  while (ResidentPages(blocks, kArenaBlock) > freed_resident / 10 && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(20));
  }
  EXPECT_LE(ResidentPages(blocks, kArenaBlock), freed_resident / 10)
      << "of " << freed_resident << " resident after free()";
  std::free(pin);
}

}  // namespace
}  // namespace embert::server
