// The calls of one episode between embert-sim and embertd (DESIGN §1), the
// part that `embert run`, `embert eval` (RunEpisode) and `embert dagger`
// share: open the episode and the session, Step, GetExpertAction and Act with
// their step index, close both. Every call is a TimedCall with the
// endpoints' deadline and retry policy, its time and retries added up.
//
//   EpisodeLoop loop(endpoints, &time, &retries);
//   loop.OpenEpisode(create, &episode);  loop.OpenSession(episode, policy, options);
//   loop.Step(i, &step, &out);  loop.Act(i, &act, &response);  ...
//   loop.Close();  // also when the loop is destroyed
#ifndef EMBERT_CLIENT_EPISODE_LOOP_H_
#define EMBERT_CLIENT_EPISODE_LOOP_H_

#include <map>
#include <string>

#include "absl/status/status.h"
#include "embert/client/episode_runner.h"

namespace embert::client {

class EpisodeLoop {
 public:
  // `time` and `retries` outlive the loop; sim_call_ms and agent_call_ms
  // grow by each call's client-observed time, sim_world/render/queue_ms by
  // the simulator's, model_ms and agent_server_ms by embertd's.
  EpisodeLoop(const Endpoints& endpoints, TimeSplit* time, int* retries);
  EpisodeLoop(const EpisodeLoop&) = delete;
  EpisodeLoop& operator=(const EpisodeLoop&) = delete;
  ~EpisodeLoop() { Close(); }

  // CreateEpisode with a fresh proposed id each attempt.
  absl::Status OpenEpisode(v1::CreateEpisodeRequest create, v1::CreateEpisodeResponse* episode);
  // CreateSession with the episode's language, the policy preset ("" for the
  // server's default) and its overrides. INVALID_ARGUMENT without embertd.
  absl::Status OpenSession(const v1::CreateEpisodeResponse& episode, const std::string& policy,
                           const std::map<std::string, std::string>& policy_options);
  // Step number `i` of the session (its index makes a retry safe).
  absl::Status Step(int i, v1::StepRequest* step, v1::StepResponse* out);
  // The simulator's expert's action for the current state.
  absl::Status ExpertAction(v1::GetExpertActionResponse* out);
  // Act number `i` of the episode (its index makes a retry safe).
  absl::Status Act(int i, v1::ActRequest* req, v1::ActResponse* out);
  // Frees the episode and the session, once; a failure to close is not reported.
  void Close();

  const std::string& episode_id() const { return episode_id_; }
  const std::string& session_id() const { return session_id_; }

 private:
  absl::Status Sim(const std::function<grpc::Status(grpc::ClientContext*)>& call, const std::string& key);
  absl::Status Agent(const std::function<grpc::Status(grpc::ClientContext*)>& call, const std::string& key);

  const Endpoints& ep_;
  TimeSplit* time_;
  int* retries_;
  std::string episode_id_, session_id_;
};

// The CreateEpisode request of `o` (task ref, annotation, limits, labels,
// frames); INVALID_ARGUMENT naming a malformed generated/<split>/<seed> ref.
absl::StatusOr<v1::CreateEpisodeRequest> EpisodeRequest(const EpisodeRunOptions& o);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_EPISODE_LOOP_H_
