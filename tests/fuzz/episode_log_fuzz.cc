// Fuzz target for embert-sim's state_dir (service/episode_journal.h): the
// input is one episode's log file, put in a fresh state_dir as the episode's
// <id>.log (the id its first record names when that is a short id of
// [0-9a-f]), once as it is and once with every frame's checksum made right.
// The start-up path reads it: a SimulatorService opens the journal and
// RestoreEpisodes rebuilds the episode by replaying its actions on a render
// thread (the render pool is started once: EGL, llvmpipe headless), or drops
// it. At most one episode comes back.
#include <filesystem>

#include "absl/synchronization/notification.h"
#include "embert/rpc/record_log.h"
#include "embert/sim/alfred.h"
#include "embert/state/v1/episode_record.pb.h"
#include "fuzz_target.h"
#include "service/render_pool.h"
#include "service/simulator_service.h"
#include "service/validate.h"

namespace {

namespace sw = embert::sim_worker;

struct Fixture {
  std::unique_ptr<sw::RenderPool> pool;
  sw::SimServiceConfig config;
};
Fixture* fixture = nullptr;

// the id of the first record's episode, when it makes a plain file name
std::string EpisodeIdOf(const std::string& log) {
  size_t good = 0;
  std::string error;
  const std::vector<std::string> payloads = embert::rpc::ParseFrames(log, &good, &error);
  embert::state::v1::EpisodeRecord first;
  if (payloads.empty() || !first.ParseFromString(payloads[0])) return std::string(32, '0');
  const std::string& id = first.start().episode_id();
  const bool plain = !id.empty() && id.size() <= sw::kMaxIdLength &&
                     id.find_first_not_of("0123456789abcdef") == std::string::npos;
  return plain ? id : std::string(32, '0');
}

void Restore(const std::string& log) {
  const std::string episodes = fixture->config.state_dir + "/episodes";
  std::error_code ec;
  std::filesystem::remove_all(episodes, ec);
  std::filesystem::create_directories(episodes, ec);
  FUZZ_CHECK(embert::fuzz::WriteFileBytes(episodes + "/" + EpisodeIdOf(log) + ".log", log),
             "cannot write the log");
  sw::SimulatorService service(fixture->config, fixture->pool.get());
  absl::Status opened = service.OpenStateDir(/*sync=*/false);
  FUZZ_CHECK(opened.ok(), "the state_dir does not open: %s", opened.ToString().c_str());
  absl::Notification done;
  int restored = 0;
  FUZZ_CHECK(fixture->pool->Submit([&](sw::RenderSlot& slot) {
    restored = service.RestoreEpisodes(slot);
    done.Notify();
  }),
             "the render pool is stopped");
  done.WaitForNotification();
  FUZZ_CHECK(restored <= 1 && service.registry().size() == restored, "one log restored %d episodes (%d open)",
             restored, service.registry().size());
  FUZZ_CHECK(!embert::fuzz::ExpectAccepted() || restored == 1, "a seed log restored nothing");
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  embert::fuzz::QuietLogs();
  fixture = new Fixture;
  auto pool = sw::RenderPool::Start(1, {});
  FUZZ_CHECK(pool.ok(), "%s", pool.status().ToString().c_str());
  fixture->pool = *std::move(pool);
  fixture->config.alfred_root = embert::sim::DefaultAlfredRoot();
  fixture->config.state_dir = embert::fuzz::ScratchDir("episode_log");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const std::string& log : embert::fuzz::AsWrittenAndChecksummed(data, size)) Restore(log);
  return 0;
}
