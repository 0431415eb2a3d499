// CVODE integration of temperatures and dirt with threshold root-finding.
#include "embert/sim/dynamics.h"

#include <cvode/cvode.h>
#include <cvode/cvode_diag.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace embert::sim {

struct DynamicsCallbacks {
  static int Rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
    const auto* d = static_cast<const Dynamics*>(user);
    const sunrealtype* in = N_VGetArrayPointer(y);
    sunrealtype* out = N_VGetArrayPointer(ydot);
    const size_t n = d->bodies_.size();
    for (size_t i = 0; i < n; ++i) {
      const Environment& e = d->env_[i];
      out[2 * i] = -e.rate * (in[2 * i] - e.temperature);
      out[2 * i + 1] = -e.wash_rate * in[2 * i + 1];
    }
    return 0;
  }

  // g = [T - hot, T - cold, d - clean] per body
  static int Roots(sunrealtype, N_Vector y, sunrealtype* g, void* user) {
    const auto* d = static_cast<const Dynamics*>(user);
    const sunrealtype* in = N_VGetArrayPointer(y);
    const size_t n = d->bodies_.size();
    for (size_t i = 0; i < n; ++i) {
      g[3 * i] = in[2 * i] - d->params_.hot_threshold;
      g[3 * i + 1] = in[2 * i] - d->params_.cold_threshold;
      g[3 * i + 2] = in[2 * i + 1] - d->params_.clean_threshold;
    }
    return 0;
  }
};

namespace {

absl::Status CvodeError(const char* call, int flag) {
  return absl::InternalError(absl::StrCat("CVODE ", call, " failed with flag ", flag));
}

}  // namespace

absl::StatusOr<std::unique_ptr<Dynamics>> Dynamics::Create(const std::vector<ThermalBody>& bodies, double t0,
                                                           const DynamicsParams& params) {
  std::unique_ptr<Dynamics> d(new Dynamics());
  d->params_ = params;
  d->bodies_ = bodies;
  d->t_ = t0;
  d->env_.assign(bodies.size(), Environment{params.room_temperature, params.room_rate, 0.0});
  if (absl::Status s = d->Init(); !s.ok()) return s;
  return d;
}

absl::Status Dynamics::Init() {
  if (bodies_.empty()) return absl::OkStatus();
  SUNContext ctx = nullptr;
  if (int f = SUNContext_Create(nullptr, &ctx); f != 0) return CvodeError("SUNContext_Create", f);
  sunctx_ = ctx;
  const auto n = static_cast<sunindextype>(2 * bodies_.size());
  N_Vector y = N_VNew_Serial(n, ctx);
  if (y == nullptr) return absl::InternalError("CVODE N_VNew_Serial returned null");
  y_ = y;
  sunrealtype* v = N_VGetArrayPointer(y);
  for (size_t i = 0; i < bodies_.size(); ++i) {
    v[2 * i] = bodies_[i].temperature;
    v[2 * i + 1] = bodies_[i].dirt;
  }
  void* mem = CVodeCreate(CV_BDF, ctx);
  if (mem == nullptr) return absl::InternalError("CVODE CVodeCreate returned null");
  cvode_ = mem;
  if (int f = CVodeInit(mem, DynamicsCallbacks::Rhs, t_, y); f != CV_SUCCESS)
    return CvodeError("CVodeInit", f);
  if (int f = CVodeSStolerances(mem, params_.rel_tol, params_.abs_tol); f != CV_SUCCESS)
    return CvodeError("CVodeSStolerances", f);
  if (int f = CVodeSetUserData(mem, this); f != CV_SUCCESS) return CvodeError("CVodeSetUserData", f);
  // the system is diagonal, so CVDiag's Jacobian approximation is exact
  if (int f = CVDiag(mem); f != CV_SUCCESS) return CvodeError("CVDiag", f);
  if (int f = CVodeSetMaxNumSteps(mem, 100000); f != CV_SUCCESS) return CvodeError("CVodeSetMaxNumSteps", f);
  const int nroots = static_cast<int>(3 * bodies_.size());
  if (int f = CVodeRootInit(mem, nroots, DynamicsCallbacks::Roots); f != CV_SUCCESS)
    return CvodeError("CVodeRootInit", f);
  // only rising through hot, falling through cold and falling through clean count
  std::vector<int> dir(static_cast<size_t>(nroots));
  for (size_t i = 0; i < bodies_.size(); ++i) {
    dir[3 * i] = 1;
    dir[3 * i + 1] = -1;
    dir[3 * i + 2] = -1;
  }
  if (int f = CVodeSetRootDirection(mem, dir.data()); f != CV_SUCCESS)
    return CvodeError("CVodeSetRootDirection", f);
  CVodeSetNoInactiveRootWarn(mem);
  // rates are ~0.4/s: a first step of 0.05 s skips most of CVODE's ramp-up after a restart
  if (int f = CVodeSetInitStep(mem, 0.05); f != CV_SUCCESS) return CvodeError("CVodeSetInitStep", f);
  needs_reinit_ = false;
  return absl::OkStatus();
}

Dynamics::~Dynamics() {
  if (cvode_ != nullptr) CVodeFree(&cvode_);
  if (y_ != nullptr) N_VDestroy(static_cast<N_Vector>(y_));
  if (sunctx_ != nullptr) {
    SUNContext ctx = static_cast<SUNContext>(sunctx_);
    SUNContext_Free(&ctx);
  }
}

void Dynamics::SetBody(int i, const ThermalBody& body) {
  bodies_[static_cast<size_t>(i)] = body;
  if (y_ != nullptr) {
    sunrealtype* v = N_VGetArrayPointer(static_cast<N_Vector>(y_));
    v[2 * i] = body.temperature;
    v[2 * i + 1] = body.dirt;
  }
  needs_reinit_ = true;
}

long Dynamics::num_steps() const {
  long n = 0;
  if (cvode_ != nullptr) CVodeGetNumSteps(cvode_, &n);
  return n;
}

double Dynamics::ClosedFormTemperature(double t0_temp, const Environment& env, double t) {
  return env.temperature + (t0_temp - env.temperature) * std::exp(-env.rate * t);
}

absl::Status Dynamics::Advance(double dt, const std::vector<Environment>& env,
                               std::vector<DynamicsEvent>* events) {
  if (env.size() != bodies_.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("dynamics: ", env.size(), " environments for ", bodies_.size(), " bodies"));
  }
  const double t_end = t_ + dt;
  if (bodies_.empty() || dt <= 0.0) {
    t_ = t_end;
    return absl::OkStatus();
  }
  if (!(env == env_)) {
    env_ = env;
    needs_reinit_ = true;
  }
  if (AtRest()) {
    t_ = t_end;
    needs_reinit_ = true;
    ++skipped_steps_;
    return absl::OkStatus();
  }
  if (needs_reinit_) {
    if (absl::Status s = Restart(); !s.ok()) return s;
  }
  if (absl::Status s = IntegrateTo(t_end, events); !s.ok()) return s;
  needs_reinit_ |= SnapToSetPoints();
  t_ = t_end;
  return absl::OkStatus();
}

bool Dynamics::AtRest() const {
  // every derivative is exactly zero, so the state does not change
  bool at_rest = true;
  for (size_t i = 0; i < bodies_.size() && at_rest; ++i) {
    at_rest = (env_[i].rate == 0.0 || bodies_[i].temperature == env_[i].temperature) &&
              (env_[i].wash_rate == 0.0 || bodies_[i].dirt == 0.0);
  }
  return at_rest;
}

absl::Status Dynamics::Restart() {
  // a switch changed (or time jumped while at rest): restart from the current state
  N_Vector y = static_cast<N_Vector>(y_);
  sunrealtype* v = N_VGetArrayPointer(y);
  for (size_t i = 0; i < bodies_.size(); ++i) {
    v[2 * i] = bodies_[i].temperature;
    v[2 * i + 1] = bodies_[i].dirt;
  }
  if (int f = CVodeReInit(cvode_, t_, y); f != CV_SUCCESS) return CvodeError("CVodeReInit", f);
  needs_reinit_ = false;
  return absl::OkStatus();
}

absl::Status Dynamics::IntegrateTo(double t_end, std::vector<DynamicsEvent>* events) {
  // no stop time: CVODE may step past t_end and interpolate; a switch change re-inits
  N_Vector y = static_cast<N_Vector>(y_);
  double t = t_;
  root_info_.resize(3 * bodies_.size());  // no allocation after the first step
  while (t < t_end) {
    const int f = CVode(cvode_, t_end, y, &t, CV_NORMAL);
    if (f == CV_ROOT_RETURN) {
      CVodeGetRootInfo(cvode_, root_info_.data());
      MarkCrossings(t, events);
      continue;
    }
    if (f < 0) return CvodeError("CVode", f);
  }
  return absl::OkStatus();
}

void Dynamics::MarkCrossings(double t, std::vector<DynamicsEvent>* events) {
  const std::vector<int>& info = root_info_;
  for (size_t i = 0; i < bodies_.size(); ++i) {
    ThermalBody& b = bodies_[i];
    if (info[3 * i] > 0 && !b.heated) {
      b.heated = true;
      if (events) events->push_back({static_cast<int>(i), DynamicsEvent::kHeated, t});
    }
    if (info[3 * i + 1] < 0 && !b.cooled) {
      b.cooled = true;
      if (events) events->push_back({static_cast<int>(i), DynamicsEvent::kCooled, t});
    }
    if (info[3 * i + 2] < 0 && !b.clean) {
      b.clean = true;
      if (events) events->push_back({static_cast<int>(i), DynamicsEvent::kCleaned, t});
    }
  }
}

bool Dynamics::SnapToSetPoints() {
  // a body within the snap distance of its set point is put on it, so it comes to rest
  sunrealtype* v = N_VGetArrayPointer(static_cast<N_Vector>(y_));
  bool snapped = false;
  for (size_t i = 0; i < bodies_.size(); ++i) {
    double& temp = v[2 * i];
    double& dirt = v[2 * i + 1];
    if (temp != env_[i].temperature && std::abs(temp - env_[i].temperature) < params_.snap) {
      temp = env_[i].temperature;
      snapped = true;
    }
    if (dirt != 0.0 && env_[i].wash_rate > 0.0 && std::abs(dirt) < params_.snap) {
      dirt = 0.0;
      snapped = true;
    }
    bodies_[i].temperature = temp;
    bodies_[i].dirt = dirt;
  }
  return snapped;
}

}  // namespace embert::sim
