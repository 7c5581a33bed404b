#include "vortexd/tether/cvode.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/LU>

#include <cmath>
#include <exception>
#include <sstream>
#include <utility>

namespace vortexd::tether {

namespace {
std::string compose(const std::string& function, int code, const std::string& detail) {
  std::ostringstream os;
  os << function << " failed";
  if (code != 0) os << " (return code " << code << ")";
  if (!detail.empty()) os << ": " << detail;
  return os.str();
}
// CVODE's Newton matrix M = I - gamma J (a SUNDIALS dense matrix, column-major) factorised with
// Eigen's partial-pivoting LU: the same method as SUNLinSol_Dense, but vectorised; for the
// kite's 62 states it takes a fraction of the time, and CVODE refactorises at most steps after
// the re-initialisation of every co-simulation step (see checkpoint()).
struct EigenDenseLU {
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  sunindextype last_flag = 0;

  static EigenDenseLU* of(SUNLinearSolver s) { return static_cast<EigenDenseLU*>(s->content); }
  static Eigen::Map<Eigen::MatrixXd> map(SUNMatrix a) {
    return {SUNDenseMatrix_Data(a), static_cast<Eigen::Index>(SUNDenseMatrix_Rows(a)),
            static_cast<Eigen::Index>(SUNDenseMatrix_Columns(a))};
  }
  static SUNLinearSolver_Type type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
  static SUNLinearSolver_ID id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
  static int setup(SUNLinearSolver s, SUNMatrix a) noexcept {
    EigenDenseLU& self = *of(s);
    try {
      self.lu.compute(map(a));
    } catch (...) {
      return self.last_flag = SUNLS_PACKAGE_FAIL_UNREC;
    }
    // A zero pivot: singular; CVODE treats this as recoverable (it retries with a smaller step).
    const auto d = self.lu.matrixLU().diagonal();
    for (Eigen::Index i = 0; i < d.size(); ++i)
      if (d[i] == 0.0 || !std::isfinite(d[i])) return self.last_flag = SUNLS_LUFACT_FAIL;
    return self.last_flag = SUNLS_SUCCESS;
  }
  static int solve(SUNLinearSolver s, SUNMatrix, N_Vector x, N_Vector b, sunrealtype) noexcept {
    EigenDenseLU& self = *of(s);
    const auto n = static_cast<Eigen::Index>(N_VGetLength(b));
    Eigen::Map<Eigen::VectorXd> out(N_VGetArrayPointer(x), n);
    out = self.lu.solve(Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(b), n));
    return self.last_flag = SUNLS_SUCCESS;
  }
  static sunindextype last(SUNLinearSolver s) { return of(s)->last_flag; }
  static int destroy(SUNLinearSolver s) {
    if (!s) return SUNLS_SUCCESS;
    delete of(s);
    s->content = nullptr;
    SUNLinSolFreeEmpty(s);
    return SUNLS_SUCCESS;
  }
  /// A new solver (nullptr if SUNDIALS cannot allocate one).
  static SUNLinearSolver make(SUNContext ctx) {
    SUNLinearSolver s = SUNLinSolNewEmpty(ctx);
    if (!s) return nullptr;
    s->content = new EigenDenseLU();
    s->ops->gettype = &type;
    s->ops->getid = &id;
    s->ops->setup = &setup;
    s->ops->solve = &solve;
    s->ops->lastflag = &last;
    s->ops->free = &destroy;
    return s;
  }
};

// Vectorised copy and I + c A for SUNDIALS dense matrices (CVODE forms M = I - gamma J by a copy
// of the saved Jacobian and scaleaddi at every refactorisation; the stock element-by-element
// versions took a third of the tether's time). Installed on a dense matrix with install(), and
// by its clone op on the clones CVODE makes of it (the saved Jacobian).
struct FastDenseOps {
  static Eigen::Map<Eigen::MatrixXd> map(SUNMatrix a) { return EigenDenseLU::map(a); }
  static int copy(SUNMatrix a, SUNMatrix b) {
    if (SUNDenseMatrix_Rows(a) != SUNDenseMatrix_Rows(b) ||
        SUNDenseMatrix_Columns(a) != SUNDenseMatrix_Columns(b))
      return SUNMAT_ILL_INPUT;
    map(b) = map(a);
    return SUNMAT_SUCCESS;
  }
  static int scale_add_identity(sunrealtype c, SUNMatrix a) {
    auto m = map(a);
    m *= c;
    m.diagonal().array() += 1.0;
    return SUNMAT_SUCCESS;
  }
  static SUNMatrix clone(SUNMatrix a) {
    SUNMatrix b = SUNDenseMatrix(SUNDenseMatrix_Rows(a), SUNDenseMatrix_Columns(a), a->sunctx);
    if (b) install(b);
    return b;
  }
  static void install(SUNMatrix a) {
    a->ops->copy = &copy;
    a->ops->scaleaddi = &scale_add_identity;
    a->ops->clone = &clone;
  }
};

}  // namespace

CvodeError::CvodeError(const std::string& function, int code, const std::string& detail)
    : std::runtime_error(compose(function, code, detail)), function_(function), code_(code) {}

struct Integrator::Impl {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  Integrator::Rhs rhs;
  int n = 0;
  Eigen::VectorXd ybuf, ydotbuf;   // the rhs works on Eigen vectors; copied from/to N_Vectors
  std::string last_message;        // CVODE's last error message (error handler)
  std::string rhs_exception;       // what() of an exception thrown by the user's rhs

  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }

  void check(int flag, const char* function) {
    if (flag < 0) {
      std::string detail = last_message;
      if (!rhs_exception.empty()) {
        detail += (detail.empty() ? "" : "; ") + std::string("rhs threw: ") + rhs_exception;
      }
      last_message.clear();
      rhs_exception.clear();
      throw CvodeError(function, flag, detail);
    }
  }
  template <class P>
  P* check_ptr(P* p, const char* function) {
    if (!p) throw CvodeError(function, 0, "returned NULL");
    return p;
  }

  static int rhs_c(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) noexcept {
    auto* self = static_cast<Impl*>(user_data);
    try {
      const sunrealtype* yd = N_VGetArrayPointer(y);
      for (int i = 0; i < self->n; ++i) self->ybuf[i] = yd[i];
      self->ydotbuf.setZero(self->n);
      const int flag = self->rhs(t, self->ybuf, self->ydotbuf);
      if (flag != 0) return flag;
      if (self->ydotbuf.size() != self->n) {
        self->rhs_exception = "rhs resized ydot";
        return -1;
      }
      if (!self->ydotbuf.allFinite()) return 1;
      sunrealtype* out = N_VGetArrayPointer(ydot);
      for (int i = 0; i < self->n; ++i) out[i] = self->ydotbuf[i];
      return 0;
    } catch (const std::exception& e) {
      self->rhs_exception = e.what();
      return -1;
    } catch (...) {
      self->rhs_exception = "unknown exception";
      return -1;
    }
  }

  static void err_c(int error_code, const char* module, const char* function, char* msg,
                    void* eh_data) noexcept {
    auto* self = static_cast<Impl*>(eh_data);
    try {
      std::ostringstream os;
      os << "[" << (module ? module : "") << " " << (function ? function : "") << " "
         << error_code << "] " << (msg ? msg : "");
      self->last_message = os.str();
    } catch (...) {
    }
  }
};

Integrator::Integrator(int n, Rhs rhs, Options options)
    : impl_(std::make_unique<Impl>()), n_(n), options_(options), y_(Eigen::VectorXd::Zero(n)) {
  if (n <= 0) throw std::invalid_argument("Integrator: n must be positive");
  if (!rhs) throw std::invalid_argument("Integrator: empty rhs");
  if (!(options.rtol > 0) || !(options.atol > 0))
    throw std::invalid_argument("Integrator: tolerances must be positive");
  Impl& m = *impl_;
  m.rhs = std::move(rhs);
  m.n = n;
  m.ybuf.setZero(n);
  m.ydotbuf.setZero(n);
  m.check(SUNContext_Create(nullptr, &m.ctx), "SUNContext_Create");
  m.y = m.check_ptr(N_VNew_Serial(n, m.ctx), "N_VNew_Serial");
  N_VConst(0.0, m.y);
  m.A = m.check_ptr(SUNDenseMatrix(n, n, m.ctx), "SUNDenseMatrix");
  FastDenseOps::install(m.A);
  m.LS = m.check_ptr(EigenDenseLU::make(m.ctx), "SUNLinSolNewEmpty");
  m.mem = m.check_ptr(CVodeCreate(CV_BDF, m.ctx), "CVodeCreate");
  m.check(CVodeSetErrHandlerFn(m.mem, &Impl::err_c, &m), "CVodeSetErrHandlerFn");
}

Integrator::~Integrator() = default;
Integrator::Integrator(Integrator&&) noexcept = default;
Integrator& Integrator::operator=(Integrator&&) noexcept = default;

void Integrator::reset(double t, const Eigen::VectorXd& y) {
  if (!impl_) throw std::logic_error("Integrator::reset on a moved-from integrator");
  if (y.size() != n_) throw std::invalid_argument("Integrator::reset: wrong state size");
  if (!y.allFinite() || !std::isfinite(t))
    throw std::invalid_argument("Integrator::reset: non-finite state");
  Impl& m = *impl_;
  sunrealtype* d = N_VGetArrayPointer(m.y);
  for (int i = 0; i < n_; ++i) d[i] = y[i];
  if (!initialized_) {
    m.check(CVodeInit(m.mem, &Impl::rhs_c, t, m.y), "CVodeInit");
    m.check(CVodeSetUserData(m.mem, &m), "CVodeSetUserData");
    m.check(CVodeSStolerances(m.mem, options_.rtol, options_.atol), "CVodeSStolerances");
    m.check(CVodeSetLinearSolver(m.mem, m.LS, m.A), "CVodeSetLinearSolver");
    m.check(CVodeSetMaxOrd(m.mem, options_.max_order), "CVodeSetMaxOrd");
    m.check(CVodeSetMaxNumSteps(m.mem, options_.max_num_steps), "CVodeSetMaxNumSteps");
    if (options_.max_step > 0)
      m.check(CVodeSetMaxStep(m.mem, options_.max_step), "CVodeSetMaxStep");
    initialized_ = true;
  } else {
    m.check(CVodeReInit(m.mem, t, m.y), "CVodeReInit");
  }
  // CVodeReInit keeps optional inputs, but the initial step is set every time so that both
  // paths are the same computation.
  m.check(CVodeSetInitStep(m.mem, options_.initial_step), "CVodeSetInitStep");
  t_ = t;
  y_ = y;
}

Eigen::VectorXd Integrator::advance(double t_out) {
  if (!impl_) throw std::logic_error("Integrator::advance on a moved-from integrator");
  if (!initialized_) throw std::logic_error("Integrator::advance before reset()");
  if (!std::isfinite(t_out)) throw std::invalid_argument("Integrator::advance: non-finite t_out");
  if (t_out < t_) throw std::invalid_argument("Integrator::advance: t_out behind current time");
  if (t_out == t_) return y_;
  Impl& m = *impl_;
  m.check(CVodeSetStopTime(m.mem, t_out), "CVodeSetStopTime");
  sunrealtype t_reached = t_;
  const int flag = CVode(m.mem, t_out, m.y, &t_reached, CV_NORMAL);
  m.check(flag, "CVode");
  if (t_reached != t_out) {
    std::ostringstream os;
    os << "reached t = " << t_reached << " instead of " << t_out;
    throw CvodeError("CVode", flag, os.str());
  }
  const sunrealtype* d = N_VGetArrayPointer(m.y);
  for (int i = 0; i < n_; ++i) y_[i] = d[i];
  t_ = t_out;
  return y_;
}

Integrator::State Integrator::checkpoint() {
  State s = state();
  reset(s.t, s.y);
  return s;
}

Integrator::Stats Integrator::stats() const {
  Stats s;
  if (!impl_ || !initialized_) return s;
  Impl& m = *impl_;
  m.check(CVodeGetNumSteps(m.mem, &s.steps), "CVodeGetNumSteps");
  m.check(CVodeGetNumRhsEvals(m.mem, &s.rhs_evals), "CVodeGetNumRhsEvals");
  m.check(CVodeGetNumLinRhsEvals(m.mem, &s.jac_rhs_evals), "CVodeGetNumLinRhsEvals");
  m.check(CVodeGetNumJacEvals(m.mem, &s.jac_evals), "CVodeGetNumJacEvals");
  m.check(CVodeGetNumLinSolvSetups(m.mem, &s.lin_setups), "CVodeGetNumLinSolvSetups");
  m.check(CVodeGetNumErrTestFails(m.mem, &s.error_test_fails), "CVodeGetNumErrTestFails");
  m.check(CVodeGetNumNonlinSolvIters(m.mem, &s.nonlin_iters), "CVodeGetNumNonlinSolvIters");
  m.check(CVodeGetNumNonlinSolvConvFails(m.mem, &s.nonlin_conv_fails),
          "CVodeGetNumNonlinSolvConvFails");
  if (s.steps > 0) {
    m.check(CVodeGetLastStep(m.mem, &s.last_step), "CVodeGetLastStep");
    m.check(CVodeGetLastOrder(m.mem, &s.last_order), "CVodeGetLastOrder");
  }
  return s;
}

}  // namespace vortexd::tether
