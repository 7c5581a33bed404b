// Co-simulation master of the Vortexje paper (../shared/KITE.md, "Wind and master").
//
// Several simulators (e.g. the panel-method aerodynamics and the tether) step in turns over
// the same interval [t, t+h]. In adaptive mode, the step h is accepted when the concatenated
// state y of all simulators satisfies the linearity test
//
//     | ||y(t+h) - y(t)|| - ||dy/dt(t)|| h | / (||dy/dt(t)|| h) < epsilon
//
// (accepted also when ||dy/dt|| h == 0). Otherwise every simulator is restored to its state
// before the step and h is halved, down to h0; at h0 the step is accepted anyway and counted in
// MasterStats::forced_at_h0. After every doubling_period (T_h) consecutive accepted steps at the
// same step size, h is doubled, up to h1. A halving, or a step forced at h0, restarts that
// count (a forced step does not count towards doubling). The first step is
// tried with h = h0. Paper values: h0 = 1e-6 s, h1 = 5e-3 s, T_h = 10, epsilon = 0.1.
//
// In fixed-step mode (adaptive = false) every step has length fixed_step, no linearity test
// is done and no step is rejected (except by force_reject).
//
// Time starts at 0. Master does not own the simulators.
#pragma once

#include <Eigen/Dense>

#include <functional>
#include <vector>

namespace vortexd::cosim {

// One participant of the co-simulation.
class Simulator {
public:
  virtual ~Simulator() = default;
  // Keep one checkpoint: the state before the current step (overwrites the previous one).
  virtual void save() = 0;
  // Return to the checkpoint taken by the last save(). May be called several times per save().
  virtual void restore() = 0;
  // Advance from time t to t + h.
  virtual void step(double t, double h) = 0;
  // y used by the linearity test; may be empty for a simulator that does not take part.
  virtual Eigen::VectorXd state() const = 0;
  // dy/dt at the current time; same size as state().
  virtual Eigen::VectorXd derivative() const = 0;
};

struct MasterOptions {
  double h0 = 1e-6;         // smallest step [s]; at h0 a step is accepted anyway
  double h1 = 5e-3;         // largest step [s]
  double epsilon = 0.1;     // tolerance of the linearity test
  int doubling_period = 10; // T_h: h is doubled after this many consecutive accepted steps
  bool adaptive = true;     // false: fixed-step mode with step fixed_step
  double fixed_step = 5e-3; // step of fixed-step mode [s]
  // Test hook (may be empty). Called as force_reject(step, attempt) after each attempt, where
  // step is the 0-based index of the step being taken (= number of steps accepted so far) and
  // attempt the 0-based attempt within that step. When it returns true the attempt is rejected
  // as if the linearity test had failed (simulators restored, counted in MasterStats::rejected
  // and StepRecord::rejections) but WITHOUT halving: the same h is retried, and the doubling
  // count is not reset, so the step-size schedule is the same as without the hook.
  // It applies in both modes. A hook that always returns true never terminates.
  std::function<bool(int step, int attempt)> force_reject;

  // Throws std::invalid_argument naming the offending field, e.g. "h0 = 0: must be > 0".
  // Checks h0 > 0, h1 >= h0, epsilon > 0, doubling_period >= 1, fixed_step > 0.
  void validate() const;
};

struct MasterStats {
  long accepted = 0;     // accepted steps
  long rejected = 0;     // rejected attempts (linearity test failed or force_reject)
  long forced_at_h0 = 0; // steps accepted at h <= h0 although the linearity test failed
  // Smallest / largest step length accepted, not counting a last step shortened to land on
  // t_end (see StepRecord::h for that). Before the first step: h_min = +inf, h_max = 0.
  double h_min = 0.0;
  double h_max = 0.0;
};

struct StepRecord {
  double t = 0.0;     // time at the END of the accepted step
  double h = 0.0;     // length of the accepted step
  int rejections = 0; // attempts rejected before acceptance
};

class Master {
public:
  // sims must be non-empty and hold no null pointer; options are validated.
  // Throws std::invalid_argument otherwise.
  Master(std::vector<Simulator*> sims, MasterOptions options = {});

  double time() const { return t_; }
  // The step size the next step will try (before shortening to land on t_end).
  double step_size() const { return h_; }
  const MasterStats& stats() const { return stats_; }
  const MasterOptions& options() const { return opt_; }

  // Take one accepted step.
  StepRecord advance();

  // Advance until time() == t_end exactly; the last step is shortened to land on t_end (a
  // remainder within 1e-9 h of a full step is taken as one step ending on t_end). on_step is
  // called after every accepted step. Does nothing when t_end <= time().
  void run_until(double t_end, const std::function<void(const StepRecord&)>& on_step = {});

private:
  StepRecord advance_to(double t_limit);
  bool linear_enough(const Eigen::VectorXd& y0, const Eigen::VectorXd& dy0, double h) const;
  Eigen::VectorXd all_states() const;
  Eigen::VectorXd all_derivatives() const;
  void save_all();
  void restore_all();
  void step_all(double h);

  std::vector<Simulator*> sims_;
  MasterOptions opt_;
  MasterStats stats_;
  double t_ = 0.0;
  double h_ = 0.0;
  int since_change_ = 0; // consecutive accepted steps at the current h
};

} // namespace vortexd::cosim
