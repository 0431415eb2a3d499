// embertd gives memory back when sessions end: a fixed mmap threshold keeps
// large blocks (a session's decoder memory) out of the malloc arenas, and the
// reaper frees the model's step buffers after the last session, even one that
// opened and closed between two of its ticks.
#include <malloc.h>
#include <stdlib.h>

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <string>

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

TEST(ReturnFreedMemoryTest, ShortSessionsStillFreeTheStepBuffersAfterTheLastCloses) {
  absl::StatusOr<std::string> dir = testing::RandomModelDir("tiny", 3);
  ASSERT_TRUE(dir.ok()) << dir.status();
  absl::StatusOr<std::unique_ptr<model::Model>> model = model::Model::Load(*dir);
  ASSERT_TRUE(model.ok()) << model.status();
  ServerConfig config;
  config.model_dir = *dir;
  config.threads = 1;
  config.max_queue_delay_us = 0;
  const std::string sock = testing::FreshDir("memory_return") + "/embertd.sock";
  config.listen = {"unix:" + sock};
  absl::StatusOr<std::unique_ptr<EmbertServer>> server = EmbertServer::Start(config, **model);
  ASSERT_TRUE(server.ok()) << server.status();
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::MakeChannel("unix:" + sock);
  ASSERT_TRUE(channel.ok()) << channel.status();
  std::unique_ptr<v1::Agent::Stub> agent = v1::Agent::NewStub(*channel);
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(agent->GetModelInfo(&ctx, {}, &info).ok());
  }
  // a tick that happened to see one of them open is unlikely for all three
  for (int i = 0; i < 3; ++i) {
    ShortSession(*agent, **model, info);
    absl::Time deadline = absl::Now() + absl::Seconds(2);
    while ((*model)->scratch_buffers() > 0 && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(10));
    EXPECT_EQ((*model)->scratch_buffers(), 0) << "session " << i;
  }
}

}  // namespace
}  // namespace embert::server
