// Co-simulation master: see vortexd/cosim/master.h for the contract.
#include "vortexd/cosim/master.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace vortexd::cosim {
namespace {

[[noreturn]] void bad(const char* field, double value, const std::string& reason) {
  std::ostringstream os;
  os << field << " = " << value << ": " << reason;
  throw std::invalid_argument(os.str());
}

} // namespace

void MasterOptions::validate() const {
  if (!(h0 > 0.0) || !std::isfinite(h0)) bad("h0", h0, "must be > 0 and finite");
  if (!(h1 >= h0) || !std::isfinite(h1)) {
    std::ostringstream os;
    os << "must be >= h0 (" << h0 << ") and finite";
    bad("h1", h1, os.str());
  }
  if (!(epsilon > 0.0)) bad("epsilon", epsilon, "must be > 0");
  if (doubling_period < 1) bad("doubling_period", doubling_period, "must be >= 1");
  if (!(fixed_step > 0.0) || !std::isfinite(fixed_step))
    bad("fixed_step", fixed_step, "must be > 0 and finite");
}

Master::Master(std::vector<Simulator*> sims, MasterOptions options)
    : sims_(std::move(sims)), opt_(std::move(options)) {
  opt_.validate();
  if (sims_.empty()) throw std::invalid_argument("sims: must hold at least one simulator");
  for (const Simulator* s : sims_)
    if (s == nullptr) throw std::invalid_argument("sims: null simulator");
  h_ = opt_.adaptive ? opt_.h0 : opt_.fixed_step;
  stats_.h_min = std::numeric_limits<double>::infinity();
  stats_.h_max = 0.0;
}

Eigen::VectorXd Master::all_states() const {
  std::vector<Eigen::VectorXd> parts;
  Eigen::Index n = 0;
  for (const Simulator* s : sims_) {
    parts.push_back(s->state());
    n += parts.back().size();
  }
  Eigen::VectorXd y(n);
  Eigen::Index at = 0;
  for (const auto& p : parts) {
    y.segment(at, p.size()) = p;
    at += p.size();
  }
  return y;
}

Eigen::VectorXd Master::all_derivatives() const {
  std::vector<Eigen::VectorXd> parts;
  Eigen::Index n = 0;
  for (const Simulator* s : sims_) {
    parts.push_back(s->derivative());
    if (parts.back().size() != s->state().size())
      throw std::logic_error("Simulator::derivative() and state() differ in size");
    n += parts.back().size();
  }
  Eigen::VectorXd dy(n);
  Eigen::Index at = 0;
  for (const auto& p : parts) {
    dy.segment(at, p.size()) = p;
    at += p.size();
  }
  return dy;
}

void Master::save_all() {
  for (Simulator* s : sims_) s->save();
}
void Master::restore_all() {
  for (Simulator* s : sims_) s->restore();
}
void Master::step_all(double h) {
  for (Simulator* s : sims_) s->step(t_, h);
}

bool Master::linear_enough(const Eigen::VectorXd& y0, const Eigen::VectorXd& dy0,
                           double h) const {
  const double predicted = dy0.norm() * h;
  if (predicted == 0.0) return true;
  const double actual = (all_states() - y0).norm();
  return std::abs(actual - predicted) / predicted < opt_.epsilon;
}

StepRecord Master::advance() { return advance_to(std::numeric_limits<double>::infinity()); }

// The stepping loop of the paper.
StepRecord Master::advance_to(double t_limit) {
  StepRecord rec;
  save_all();
  const Eigen::VectorXd y0 = all_states();
  const Eigen::VectorXd dy0 = all_derivatives();
  const double remaining = t_limit - t_;
  bool lands = remaining <= h_ * (1.0 + 1e-9);
  double h = lands ? remaining : h_;
  bool forced_at_h0 = false;
  for (int attempt = 0;; ++attempt) {
    step_all(h);
    const bool forced = opt_.force_reject && opt_.force_reject(int(stats_.accepted), attempt);
    const bool linear = !opt_.adaptive || linear_enough(y0, dy0, h);
    if (!forced && (linear || h <= opt_.h0 * (1.0 + 1e-9))) {
      forced_at_h0 = !linear;
      break;
    }
    restore_all();
    ++rec.rejections;
    ++stats_.rejected;
    if (!forced) { // halve
      h = h_ = std::max(h / 2.0, opt_.h0);
      // A halving held at h0 lands when the rest is within rounding of h0: a landing step just
      // above h0 otherwise left a step of ~1e-16 s (the loads of which are noise over dt).
      lands = remaining <= h * (1.0 + 1e-9);
      if (lands) h = remaining;
      since_change_ = 0;
    }
  }
  // Accept: count, and double every T_h accepted steps up to h1.
  t_ = lands ? t_limit : t_ + h;
  rec.t = t_;
  rec.h = h;
  ++stats_.accepted;
  stats_.forced_at_h0 += forced_at_h0;
  if (!(lands && h < h_)) {
    stats_.h_min = std::min(stats_.h_min, h);
    stats_.h_max = std::max(stats_.h_max, h);
  }
  if (forced_at_h0) {
    since_change_ = 0; // a step that failed the test does not count towards doubling
  } else if (opt_.adaptive && ++since_change_ >= opt_.doubling_period) {
    h_ = std::min(2.0 * h_, opt_.h1);
    since_change_ = 0;
  }
  return rec;
}

void Master::run_until(double t_end, const std::function<void(const StepRecord&)>& on_step) {
  while (t_ < t_end) {
    const StepRecord rec = advance_to(t_end);
    if (on_step) on_step(rec);
  }
}

} // namespace vortexd::cosim
