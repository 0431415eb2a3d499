// The episode loop between embert-sim and embertd (DESIGN §1): observation
// from the simulator -> Step on the agent -> Act on the simulator with the
// chosen detection's mask -> next observation, with each failure reported back
// through last_action_result so that embertd applies its recovery rule. The
// simulator's expert can drive the same loop instead of the model.
#ifndef EMBERT_CLIENT_EPISODE_RUNNER_H_
#define EMBERT_CLIENT_EPISODE_RUNNER_H_

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/client/channel.h"
#include "embert/v1/agent.grpc.pb.h"
#include "embert/v1/sim.grpc.pb.h"

namespace embert::client {

enum class AgentKind { kModel, kExpert };

// "model" or "expert"; INVALID_ARGUMENT otherwise.
absl::StatusOr<AgentKind> ParseAgentKind(const std::string& name);
const char* AgentKindName(AgentKind a);

// What a model accepts, from GetModelInfo.
struct ModelLimits {
  int feature_dim = 0;
  std::array<int, 4> objects_per_view = {36, 18, 18, 18};
  std::string default_policy;  // ModelInfo.default_policy
  std::string model_dir;       // ModelInfo.model_dir: the folder embertd serves
};

// The two services; `agent` may be null for AgentKind::kExpert. Stubs are
// thread-safe, so one Endpoints serves parallel episodes.
struct Endpoints {
  v1::Simulator::Stub* sim = nullptr;
  v1::Agent::Stub* agent = nullptr;
  ModelLimits model;
  absl::Duration rpc_timeout = absl::Seconds(60);
  // calls that fail with UNAVAILABLE or DEADLINE_EXCEEDED are retried (Step and Act
  // with their index, so a retry never applies one twice)
  RetryPolicy retry;
};

// Reads the model's limits; FAILED_PRECONDITION when its visual_feature_dim
// is not the simulator's perception size (256), naming both.
absl::StatusOr<ModelLimits> FetchModelLimits(v1::Agent::Stub* agent);
inline constexpr int kSimFeatureDim = 256;

struct EpisodeRunOptions {
  // ALFRED ref "<split>/<task>/<trial>", or "generated/<split>/<seed>[/<task_type>]"
  std::string task;
  int annotation = 0;
  AgentKind agent = AgentKind::kModel;
  int max_steps = 0;       // 0: the simulator's default (1000)
  int max_failures = 0;    // 0: the simulator's default (10)
  bool frames = false;     // ask for PNG frames (recording)
  bool all_views = false;  // with frames: keep every view's frame, not only the front one
  // Ask the simulator for its ground-truth labels and embertd for the step's
  // tensors, for StepRecord's nav_target, candidates and object_logit
  // (recordings, `embert run --json`). embertd never sees the labels.
  bool details = false;
  // The session's policy preset ("" for the server's default) and per-rule
  // overrides (SessionOptions.policy, policy_options).
  std::string policy;
  std::map<std::string, std::string> policy_options;
};

// The simulator's snake_case name of a failure reason ("hand_empty"; "" for unspecified).
std::string FailureReasonName(v1::FailureReason reason);

// One Act of the episode (the final Stop included).
struct StepRecord {
  int step = 0;        // 0-based
  std::string action;  // "PickupObject"
  bool interaction = false;
  int view = -1, detection = -1;  // the chosen detection (model agent), -1 if none
  std::array<float, 4> box = {0, 0, 0, 0};
  float object_prob = 0;
  float object_logit = 0;  // its logit (EpisodeRunOptions.details only)
  // The model's navigation target (its likeliest detection over all four
  // views): view -1 when there was none; the simulator's object id with
  // EpisodeRunOptions.details.
  int nav_view = -1;
  std::string nav_target;
  // At interaction steps, with EpisodeRunOptions.details: the object ids of
  // the front view's detections in their order, the candidates the object was
  // chosen among.
  std::vector<std::string> candidates;
  int instruction_index = 0;
  std::string instruction;
  // what the session's policy changed (StepResponse.revisions), "rule:detail" in order
  std::vector<std::string> revisions;
  bool success = false;
  std::string failure;  // failure reason and message when not successful
  std::string target;   // the object the simulator resolved
  // the observation the action was chosen on (frames only): the front view's
  // PNG, or all four (front, right, back, left) with all_views, and the map
  std::vector<std::string> view_pngs;
  std::string top_down_png;
};

// Milliseconds spent, summed over the episode.
struct TimeSplit {
  double sim_call_ms = 0;      // client-observed CreateEpisode + Act + GetExpertAction
  double sim_world_ms = 0;     // server: world build and action execution
  double sim_render_ms = 0;    // server: rendering + perception (+ PNG)
  double sim_queue_ms = 0;     // server: waiting for a render thread
  double agent_call_ms = 0;    // client-observed CreateSession + Step
  double model_ms = 0;         // embertd: the model call, shared out over its batch
  double agent_server_ms = 0;  // embertd: arrival to response
};
// Adds every part of `b` to `a`.
TimeSplit& operator+=(TimeSplit& a, const TimeSplit& b);

struct EpisodeRunResult {
  std::string task;
  int annotation = 0;
  std::string task_type;
  std::string goal;
  std::vector<std::string> instructions;
  bool success = false;
  int gc_met = 0, gc_total = 0;
  int steps = 0;         // path length (failed steps included, Stop excluded)
  int expert_steps = 0;  // L*
  int failures = 0;
  std::string end_reason;              // "stop", "max_steps", "max_failures"
  double plw_success = 0, plw_gc = 0;  // per-episode weights, see EpisodeMetrics
  // steps each policy rule revised, by rule ("obstacle" -> 12), and by
  // "rule:detail" ("object_grounding:search" -> 3)
  std::map<std::string, int> revisions;
  std::map<std::string, int> revision_details;
  std::map<std::string, int> failed_actions;  // "MoveAhead blocked" -> failed steps
  int acts = 0;                               // Act calls, the final Stop included
  int retries = 0;  // calls repeated after UNAVAILABLE or DEADLINE_EXCEEDED (RetryPolicy)
  TimeSplit time;
  std::vector<StepRecord> trajectory;
};

// Runs one episode to its end and closes the session and the episode (also
// on error). `on_step`, if set, is called after each Act. Errors: the RPC's
// status with the service named ("embert-sim: ...", "embertd: ...").
absl::StatusOr<EpisodeRunResult> RunEpisode(const Endpoints& endpoints, const EpisodeRunOptions& options,
                                            const std::function<void(const StepRecord&)>& on_step = nullptr);

// A channel to `what` ("embertd", "embert-sim") at `address`, connected
// within `timeout_s`; UNAVAILABLE saying which daemon is not reachable where.
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectService(const std::string& what,
                                                              const std::string& address, int timeout_s);

// The stubs that `run` and `eval` drive episodes with; `endpoints` points
// into them (moving a Connection keeps those pointers valid).
struct Connection {
  std::unique_ptr<v1::Simulator::Stub> sim;
  std::unique_ptr<v1::Agent::Stub> agent;  // null for the expert agent
  Endpoints endpoints;
};

// Connects to embert-sim and, for the model agent, to embertd, whose model
// limits it reads; errors as ConnectService and FetchModelLimits give them.
absl::StatusOr<Connection> ConnectEndpoints(AgentKind agent, const std::string& sim_address,
                                            const std::string& agent_address, int timeout_s);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_EPISODE_RUNNER_H_
