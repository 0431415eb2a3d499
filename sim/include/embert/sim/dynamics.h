// Object state dynamics on SUNDIALS CVODE (DESIGN §4). Each body has a
// temperature T and a dirt level d:
//   dT/dt = -k (T - T_env)     k, T_env from where the body is (microwave, fridge, room)
//   dd/dt = -w d               w > 0 only under a running faucet in a sink basin
// Threshold crossings (T rising through kHot, T falling through kCold, d
// falling through kClean) are found by CVODE's root-finding and latch the
// body's heated / cooled / clean flags.
#ifndef EMBERT_SIM_DYNAMICS_H_
#define EMBERT_SIM_DYNAMICS_H_

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace embert::sim {

// Rates and set points; defaults make ALFRED's expert sequences (one action
// of kActionSeconds with the microwave on, the fridge closed or the faucet
// running) cross the thresholds, and a shorter exposure not.
struct DynamicsParams {
  double room_temperature = 20.0;  // degrees C
  double room_rate = 0.002;        // 1/s, relaxation in open air
  double microwave_temperature = 100.0;
  double microwave_rate = 0.4;  // 1/s, closed and running
  double fridge_temperature = 4.0;
  double fridge_rate = 0.4;  // 1/s, closed
  double wash_rate = 0.8;    // 1/s, under a running faucet
  double hot_threshold = 60.0;
  double cold_threshold = 8.0;
  double clean_threshold = 0.1;
  double rel_tol = 1e-7;
  double abs_tol = 1e-9;
  double snap = 1e-4;  // |T - T_env| (or dirt) below this is set to rest after a step
};

// Where a body is, as the ODE sees it.
struct Environment {
  double temperature = 20.0;  // T_env
  double rate = 0.002;        // k
  double wash_rate = 0.0;     // w
  friend bool operator==(const Environment& a, const Environment& b) {
    return a.temperature == b.temperature && a.rate == b.rate && a.wash_rate == b.wash_rate;
  }
};

// The continuous and latched state of one body.
struct ThermalBody {
  double temperature = 20.0;
  double dirt = 0.0;
  bool heated = false;
  bool cooled = false;
  bool clean = false;
};

// A threshold crossing found while advancing.
struct DynamicsEvent {
  int body = 0;
  enum Kind { kHeated, kCooled, kCleaned } kind = kHeated;
  double time = 0.0;  // simulated time of the crossing
};

class Dynamics {
 public:
  // `bodies` gives the initial state at time `t0`. Fails if CVODE cannot be set up.
  static absl::StatusOr<std::unique_ptr<Dynamics>> Create(const std::vector<ThermalBody>& bodies, double t0,
                                                          const DynamicsParams& params = {});
  ~Dynamics();
  Dynamics(const Dynamics&) = delete;
  Dynamics& operator=(const Dynamics&) = delete;

  // Integrates from time() to time() + dt with `env` (one per body) held
  // constant, appending crossings to *events (may be null). Skips CVODE when
  // every body is at rest. Returns CVODE's error, if any, with its flag.
  absl::Status Advance(double dt, const std::vector<Environment>& env, std::vector<DynamicsEvent>* events);

  // Overwrites one body's state (e.g. a slice inheriting its whole).
  void SetBody(int i, const ThermalBody& body);

  int size() const { return static_cast<int>(bodies_.size()); }
  const ThermalBody& body(int i) const { return bodies_[i]; }
  double time() const { return t_; }
  const DynamicsParams& params() const { return params_; }
  // Total internal CVODE steps taken so far (for benchmarks).
  long num_steps() const;

  // Closed form of the temperature ODE with constant environment, for tests.
  static double ClosedFormTemperature(double t0_temp, const Environment& env, double t);

 private:
  friend struct DynamicsCallbacks;
  Dynamics() = default;
  absl::Status Init();
  // true when every body sits on its set point (nothing would change)
  bool AtRest() const;
  // re-initialises CVODE from bodies_ at t_
  absl::Status Restart();
  // runs CVODE from t_ to t_end, marking crossings as they are found
  absl::Status IntegrateTo(double t_end, std::vector<DynamicsEvent>* events);
  // flags the crossings root_info_ reports at time t
  void MarkCrossings(double t, std::vector<DynamicsEvent>* events);
  // copies the state to bodies_, snapped onto set points; true if any was
  bool SnapToSetPoints();

  DynamicsParams params_;
  std::vector<ThermalBody> bodies_;
  std::vector<Environment> env_;
  std::vector<int> root_info_;  // CVodeGetRootInfo output, reused
  double t_ = 0.0;
  bool needs_reinit_ = true;
  long skipped_steps_ = 0;
  void* sunctx_ = nullptr;  // SUNContext
  void* y_ = nullptr;       // N_Vector [2 * bodies]: (T, d) pairs
  void* cvode_ = nullptr;   // CVODE memory
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_DYNAMICS_H_
