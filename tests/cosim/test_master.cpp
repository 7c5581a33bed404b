// Tests of the co-simulation master with toy simulators.
#include "vortexd/cosim/master.h"

#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

using vortexd::cosim::Master;
using vortexd::cosim::MasterOptions;
using vortexd::cosim::Simulator;
using vortexd::cosim::StepRecord;

namespace {

// Harmonic oscillator x'' = -w^2 x, y = (x, v), integrated exactly (closed form) over a step.
// save/restore copy the state exactly.
class Oscillator : public Simulator {
public:
  explicit Oscillator(double w) : w_(w) {}
  void save() override { saved_ = y_; ++saves; }
  void restore() override { y_ = saved_; ++restores; }
  void step(double, double h) override {
    const double c = std::cos(w_ * h), s = std::sin(w_ * h);
    const double x = y_(0), v = y_(1);
    y_ << x * c + v / w_ * s, -x * w_ * s + v * c;
  }
  Eigen::VectorXd state() const override { return y_; }
  Eigen::VectorXd derivative() const override {
    return Eigen::Vector2d(y_(1), -w_ * w_ * y_(0));
  }
  int saves = 0, restores = 0;

private:
  double w_;
  Eigen::VectorXd y_ = Eigen::Vector2d(1.0, 0.0);
  Eigen::VectorXd saved_ = y_;
};

// A participant that holds nothing (empty y); counts the calls of the master.
class Nothing : public Simulator {
public:
  void save() override { ++saves; }
  void restore() override { ++restores; }
  void step(double, double) override { ++steps; }
  Eigen::VectorXd state() const override { return {}; }
  Eigen::VectorXd derivative() const override { return {}; }
  int saves = 0, restores = 0, steps = 0;
};

// Stiff decay y' = -k y, integrated exactly over a step.
class Decay : public Simulator {
public:
  explicit Decay(double k) : k_(k) {}
  void save() override { saved_ = y_; }
  void restore() override { y_ = saved_; }
  void step(double, double h) override { y_ *= std::exp(-k_ * h); }
  Eigen::VectorXd state() const override { return Eigen::VectorXd::Constant(1, y_); }
  Eigen::VectorXd derivative() const override { return Eigen::VectorXd::Constant(1, -k_ * y_); }

private:
  double k_;
  double y_ = 1.0, saved_ = 1.0;
};

} // namespace

TEST(Master, OscillatorStaysOnExactSolutionAndDoubles) {
  const double w = 1.0;
  Oscillator osc(w);
  Nothing nothing;
  MasterOptions opt; // paper values
  Master master({&osc, &nothing}, opt);
  std::vector<StepRecord> recs;
  const double t_end = 1.0;
  master.run_until(t_end, [&](const StepRecord& r) {
    recs.push_back(r);
    const Eigen::VectorXd y = osc.state();
    EXPECT_NEAR(y(0), std::cos(w * r.t), 1e-12) << "t = " << r.t;
    EXPECT_NEAR(y(1), -w * std::sin(w * r.t), 1e-12) << "t = " << r.t;
  });
  ASSERT_GT(recs.size(), 130u);
  EXPECT_EQ(master.time(), t_end);
  EXPECT_EQ(recs.back().t, t_end);
  EXPECT_EQ(master.stats().rejected, 0);
  EXPECT_EQ(master.stats().forced_at_h0, 0);
  EXPECT_GE(master.stats().h_min, opt.h0);
  EXPECT_LE(master.stats().h_max, opt.h1);
  EXPECT_EQ(master.stats().h_max, opt.h1);
  // Doubling every T_h accepted steps from h0, capped at h1 (all steps but the landing one).
  for (std::size_t i = 0; i + 1 < recs.size(); ++i) {
    const double expected = std::min(opt.h0 * std::ldexp(1.0, int(i) / opt.doubling_period), opt.h1);
    EXPECT_EQ(recs[i].h, expected) << "step " << i;
    EXPECT_GE(recs[i].h, opt.h0);
    EXPECT_LE(recs[i].h, opt.h1);
  }
  EXPECT_LE(recs.back().h, opt.h1);
  // Both simulators took part in every step; no restores.
  EXPECT_EQ(nothing.steps, int(recs.size()));
  EXPECT_EQ(nothing.saves, int(recs.size()));
  EXPECT_EQ(nothing.restores, 0);
  EXPECT_EQ(osc.restores, 0);
}

TEST(Master, StiffDecayHalvesTheStep) {
  const double k = 1e4;
  Decay decay(k);
  Nothing nothing;
  MasterOptions opt;
  Master master({&decay, &nothing}, opt);
  double h_last_max = 0.0;
  long rejections = 0;
  master.run_until(0.02, [&](const StepRecord& r) {
    rejections += r.rejections;
    if (r.t > 0.01) h_last_max = std::max(h_last_max, r.h);
  });
  const auto& s = master.stats();
  EXPECT_GT(s.rejected, 0);
  EXPECT_EQ(rejections, s.rejected);
  EXPECT_EQ(s.forced_at_h0, 0);
  // Linearity holds for roughly k h < 2 epsilon: h settles well below h1.
  EXPECT_LT(s.h_max, 2.0 * 2.0 * opt.epsilon / k);
  EXPECT_LT(h_last_max, opt.h1 / 10.0);
  EXPECT_GE(s.h_min, opt.h0);
  // A rejected step restored both simulators.
  EXPECT_EQ(nothing.restores, s.rejected);
  EXPECT_EQ(nothing.steps, s.accepted + s.rejected);
  EXPECT_EQ(master.time(), 0.02);
}

TEST(Master, ForcedAtH0IsAcceptedAndCounted) {
  Decay decay(1e4);
  MasterOptions opt;
  opt.h0 = 1e-3; // far too coarse: every step fails the test and is taken at h0
  opt.h1 = 4e-3;
  Master master({&decay}, opt);
  master.run_until(0.01);
  EXPECT_EQ(master.stats().accepted, 10);
  EXPECT_EQ(master.stats().forced_at_h0, 10);
  EXPECT_EQ(master.step_size(), opt.h0);
  EXPECT_EQ(master.time(), 0.01);
}

namespace {

struct Trace {
  std::vector<double> t, h, y, x, v;
};

Trace run_traced(bool reject_first_attempt, long* rejected) {
  Decay decay(1e4);
  Oscillator osc(3.0);
  MasterOptions opt;
  if (reject_first_attempt) opt.force_reject = [](int, int attempt) { return attempt == 0; };
  Master master({&decay, &osc}, opt);
  Trace tr;
  master.run_until(0.01, [&](const StepRecord& r) {
    tr.t.push_back(r.t);
    tr.h.push_back(r.h);
    tr.y.push_back(decay.state()(0));
    tr.x.push_back(osc.state()(0));
    tr.v.push_back(osc.state()(1));
  });
  *rejected = master.stats().rejected;
  return tr;
}

} // namespace

TEST(Master, RollbackIsBitIdentical) {
  long rej_plain = 0, rej_forced = 0;
  const Trace plain = run_traced(false, &rej_plain);
  const Trace forced = run_traced(true, &rej_forced);
  ASSERT_GT(plain.t.size(), 10u);
  EXPECT_GT(rej_plain, 0); // the stiff decay halves the step in both runs
  EXPECT_EQ(rej_forced, rej_plain + long(plain.t.size()));
  EXPECT_EQ(plain.t, forced.t);
  EXPECT_EQ(plain.h, forced.h);
  EXPECT_EQ(plain.y, forced.y);
  EXPECT_EQ(plain.x, forced.x);
  EXPECT_EQ(plain.v, forced.v);
}

TEST(Master, FixedStepTakesCeilSteps) {
  for (const auto& [T, h, n] : std::vector<std::tuple<double, double, long>>{
           {0.1234, 0.01, 13}, {1.0, 5e-3, 200}, {0.05, 0.02, 3}}) {
    Decay decay(1e4); // would fail the linearity test, but fixed-step mode does not test
    MasterOptions opt;
    opt.adaptive = false;
    opt.fixed_step = h;
    Master master({&decay}, opt);
    std::vector<StepRecord> recs;
    master.run_until(T, [&](const StepRecord& r) { recs.push_back(r); });
    EXPECT_EQ(long(recs.size()), n) << "T = " << T;
    EXPECT_EQ(master.stats().accepted, n);
    EXPECT_EQ(master.stats().rejected, 0);
    EXPECT_EQ(master.time(), T);
    for (std::size_t i = 0; i + 1 < recs.size(); ++i) EXPECT_EQ(recs[i].h, h);
    EXPECT_GT(recs.back().h, 0.0);
    EXPECT_LE(recs.back().h, h * (1 + 1e-9));
  }
}

TEST(Master, OptionsValidation) {
  auto message = [](MasterOptions o) -> std::string {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  using ::testing::HasSubstr;
  MasterOptions o;
  EXPECT_EQ(message(o), "");
  o = {};
  o.h0 = 0;
  EXPECT_THAT(message(o), HasSubstr("h0 = 0: must be > 0"));
  o = {};
  o.h0 = 1e-2;
  EXPECT_THAT(message(o), HasSubstr("h1 = 0.005: must be >= h0"));
  o = {};
  o.epsilon = 0;
  EXPECT_THAT(message(o), HasSubstr("epsilon = 0: must be > 0"));
  o = {};
  o.doubling_period = 0;
  EXPECT_THAT(message(o), HasSubstr("doubling_period = 0: must be >= 1"));
  o = {};
  o.fixed_step = -1;
  EXPECT_THAT(message(o), HasSubstr("fixed_step = -1: must be > 0"));
  Nothing n;
  o = {};
  o.epsilon = -1;
  EXPECT_THROW(Master({&n}, o), std::invalid_argument);
  EXPECT_THROW(Master({}, MasterOptions{}), std::invalid_argument);
  EXPECT_THROW(Master({nullptr}, MasterOptions{}), std::invalid_argument);
}

// y' is reported as 1 but every step moves y by 2 h: no step is ever linear enough.
class NeverLinear : public Simulator {
 public:
  void save() override { saved_ = y_; }
  void restore() override { y_ = saved_; }
  void step(double, double h) override { y_ += 2.0 * h; }
  Eigen::VectorXd state() const override { return Eigen::VectorXd::Constant(1, y_); }
  Eigen::VectorXd derivative() const override { return Eigen::VectorXd::Constant(1, 1.0); }

 private:
  double y_ = 0.0, saved_ = 0.0;
};

// A landing step a rounding above h0, rejected and halved, lands at h0 instead of leaving a
// step of 1e-13 s (the Python master's cosim_spring took a step of 6.7e-16 s this way).
TEST(Master, HalvingHeldAtH0LandsWithoutASliverStep) {
  NeverLinear sim;
  MasterOptions opt;
  opt.h0 = 1e-3;
  opt.h1 = 4e-3;
  Master master({&sim}, opt);
  const double t_end = 1e-3 * (1.0 + 1e-10);
  std::vector<StepRecord> recs;
  master.run_until(t_end, [&](const StepRecord& r) { recs.push_back(r); });
  EXPECT_EQ(master.time(), t_end);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0].h, t_end);
  EXPECT_EQ(master.stats().forced_at_h0, 1);
}

TEST(Master, RunUntilLandsExactly) {
  Oscillator osc(2.0);
  Master master({&osc});
  master.run_until(0.0123456789);
  EXPECT_EQ(master.time(), 0.0123456789);
  master.run_until(0.0123456789); // no-op
  EXPECT_EQ(master.time(), 0.0123456789);
  const long n = master.stats().accepted;
  master.run_until(0.3);
  EXPECT_EQ(master.time(), 0.3);
  EXPECT_GT(master.stats().accepted, n);
  // After landing, the controller step is unchanged by the shortened step.
  EXPECT_LE(master.step_size(), 5e-3);
  EXPECT_GE(master.step_size(), 1e-6);
  // advance() takes one full step.
  const double h = master.step_size();
  const StepRecord r = master.advance();
  EXPECT_EQ(r.h, h);
  EXPECT_EQ(r.t, 0.3 + h);
  EXPECT_EQ(master.time(), r.t);
  EXPECT_NEAR(osc.state()(0), std::cos(2.0 * r.t), 1e-12);
}
