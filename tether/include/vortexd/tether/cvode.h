// RAII wrapper of SUNDIALS CVODE (6.x): BDF with a Newton iteration and a dense direct linear
// solver whose Jacobian CVODE builds by difference quotients.
//
// Save / restore: CVODE's multistep history is not part of its public API, so the integrator
// state that can be saved is (t, y). `reset(t, y)` re-initialises CVODE (CVodeReInit: order 1,
// fresh step size, fresh Jacobian) at that state, so everything that follows a reset is a pure
// function of (t, y) and of the sequence of `advance` calls: a reset to the same (t, y) followed
// by the same advance calls gives bit-identical results. A checkpoint is therefore "read (t, y)
// and reset there" (`checkpoint()`), so that the run after the checkpoint and the run after a
// restore are the same computation.
#pragma once

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace vortexd::tether {

// Thrown for every failed SUNDIALS call; what() names the SUNDIALS function, its return code
// and CVODE's own message when it gave one.
class CvodeError : public std::runtime_error {
 public:
  CvodeError(const std::string& function, int code, const std::string& detail);
  const std::string& function() const { return function_; }
  int code() const { return code_; }

 private:
  std::string function_;
  int code_;
};

class Integrator {
 public:
  // Right-hand side ydot = f(t, y). Returns 0 on success, > 0 for a recoverable failure (CVODE
  // retries with a smaller step), < 0 for a fatal one. ydot arrives sized n. The wrapper never
  // lets an exception escape into CVODE: a throwing rhs counts as a fatal failure (-1) and its
  // message is reported in the CvodeError thrown by advance(). A non-finite ydot counts as a
  // recoverable failure (1).
  using Rhs = std::function<int(double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot)>;

  struct Options {
    double rtol = 1e-6;        // relative tolerance (paper, Table 3)
    double atol = 1e-6;        // absolute tolerance, all components (paper, Table 3)
    int max_order = 5;         // BDF order limit (1..5)
    long max_num_steps = 1000000;  // per advance() call (CVODE's default is only 500)
    double max_step = 0.0;     // 0: no limit
    double initial_step = 0.0; // 0: CVODE's estimate
  };

  struct Stats {
    long steps = 0;            // CVodeGetNumSteps
    long rhs_evals = 0;        // CVodeGetNumRhsEvals (excluding Jacobian difference quotients)
    long jac_rhs_evals = 0;    // CVodeGetNumLinRhsEvals (difference-quotient Jacobian)
    long jac_evals = 0;        // CVodeGetNumJacEvals
    long lin_setups = 0;       // CVodeGetNumLinSolvSetups
    long error_test_fails = 0; // CVodeGetNumErrTestFails
    long nonlin_iters = 0;     // CVodeGetNumNonlinSolvIters
    long nonlin_conv_fails = 0;// CVodeGetNumNonlinSolvConvFails
    double last_step = 0.0;    // CVodeGetLastStep
    int last_order = 0;        // CVodeGetLastOrder
  };
  // Counters are those of CVODE since the last reset() (CVodeReInit zeroes them).

  Integrator(int n, Rhs rhs, Options options);
  Integrator(int n, Rhs rhs) : Integrator(n, std::move(rhs), Options{}) {}
  ~Integrator();
  Integrator(Integrator&&) noexcept;
  Integrator& operator=(Integrator&&) noexcept;
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  // (Re)start at (t, y): CVodeInit the first time, CVodeReInit afterwards. Exact restart.
  void reset(double t, const Eigen::VectorXd& y);
  // Integrates to exactly t_out (CV_NORMAL with CVodeSetStopTime(t_out)) and returns y(t_out).
  // t_out == t() returns the current state; t_out < t() throws std::invalid_argument.
  Eigen::VectorXd advance(double t_out);

  struct State {
    double t = 0.0;
    Eigen::VectorXd y;
  };
  // The saveable state (t, y). checkpoint() additionally resets CVODE there, so that the
  // continuation equals what a later restore(state) + the same advance calls computes.
  State state() const { return {t_, y_}; }
  State checkpoint();
  void restore(const State& s) { reset(s.t, s.y); }

  double t() const { return t_; }
  const Eigen::VectorXd& y() const { return y_; }
  int size() const { return n_; }
  const Options& options() const { return options_; }
  Stats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int n_ = 0;
  Options options_;
  double t_ = 0.0;
  Eigen::VectorXd y_;
  bool initialized_ = false;
};

}  // namespace vortexd::tether
