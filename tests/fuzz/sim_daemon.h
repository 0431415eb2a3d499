// embert-sim's real server in this process, as the Simulator target and the
// corpus maker run it: SimServer on a Unix socket under `dir`, one render
// thread (EGL; llvmpipe headless), the ALFRED root of scripts/setup, the
// two-tenant tokens file (service_call.h), a state_dir with durability =
// interval, and a day's idle timeout (a base episode lives as long as a run).
#ifndef EMBERT_TESTS_FUZZ_SIM_DAEMON_H_
#define EMBERT_TESTS_FUZZ_SIM_DAEMON_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "service/sim_server.h"

namespace embert::fuzz {

struct SimDaemon {
  std::unique_ptr<sim_worker::SimServer> server;
  std::shared_ptr<grpc::Channel> channel;
  std::string state_dir;
};

// Starts it; FUZZ_CHECK fails with the reason when it cannot.
std::unique_ptr<SimDaemon> StartSimDaemon(const std::string& dir);

// The ALFRED task the targets and the seeds open first: its expert picks
// something up within a few steps.
inline constexpr const char* kBaseTask =
    "valid_seen/pick_and_place_simple-SoapBottle-None-Cabinet-414/trial_T20190908_110131_524518";

}  // namespace embert::fuzz

#endif  // EMBERT_TESTS_FUZZ_SIM_DAEMON_H_
