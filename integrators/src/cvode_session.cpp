#include "hybridlearn/integrators/cvode_session.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_nonlinearsolver.h>
#include <sundials/sundials_types.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <exception>
#include <type_traits>
#include <utility>

namespace hybridlearn {

// The callbacks hand CVODE's arrays straight to the user as double*, which is only valid for a
// double-precision SUNDIALS build.
static_assert(std::is_same_v<realtype, double>, "hybridlearn requires a double-precision SUNDIALS build");

namespace {

// CVodeGetReturnFlagName returns a malloc'd string that the caller must free.
std::string flag_name(int flag) {
  char* raw = CVodeGetReturnFlagName(static_cast<long>(flag));
  if (raw == nullptr) return "UNKNOWN";
  std::string name(raw);
  std::free(raw);
  return name;
}

std::string compose_what(const std::string& function, int flag, const std::string& detail) {
  std::string what = function + " failed: " + flag_name(flag) + " (flag " + std::to_string(flag) + ")";
  if (!detail.empty()) what += " " + detail;
  return what;
}

// Shortest representation that round-trips, so "t=0.5" prints as such and odd times stay exact.
std::string format_double(double x) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, x);
  return res.ec == std::errc() ? std::string(buf, res.ptr) : std::to_string(x);
}

}  // namespace

CvodeError::CvodeError(const std::string& function, int flag, const std::string& detail)
    : std::runtime_error(compose_what(function, flag, detail)), function_(function), flag_(flag), detail_(detail) {}

int CvodeError::flag() const noexcept { return flag_; }
const std::string& CvodeError::function() const noexcept { return function_; }
const std::string& CvodeError::detail() const noexcept { return detail_; }

// Everything CVODE points back into (user data, error-handler data) lives here, at a stable address.
struct CvodeSession::Impl {
  int n = 0;
  int n_roots = 0;
  CvodeRhsFn rhs = nullptr;
  CvodeRootFn roots = nullptr;
  void* user = nullptr;

  SUNContext ctx = nullptr;
  N_Vector y = nullptr;  // solution vector, reused by every reinit()/advance()
  void* mem = nullptr;
  SUNNonlinearSolver nls = nullptr;

  std::vector<int> root_info;
  std::vector<int> root_dirs;  // CVodeSetRootDirection takes a non-const int*
  CvodeStats base;             // counters accumulated before the latest CVodeReInit (which zeroes them)
  bool initialized = false;    // set by the first reinit(); CVodeInit's zero state is only a placeholder
  std::string last_message;    // last message from the CVODE error handler, cleared before each call
  std::exception_ptr pending;  // exception thrown by a user callback, rethrown once CVode returns

  // First fatal (< 0) callback return of the current CVode call. SUNDIALS 6.4's fixed-point solver
  // reports a failing RHS to CVODE as a recoverable convergence failure, so CVODE would keep shrinking
  // the step towards the failure time until mxstep; remembering the failure lets every later callback
  // fail at once (CVODE then gives up within one step) and lets advance() report CV_RHSFUNC_FAIL.
  bool callback_failed = false;
  bool failed_in_roots = false;
  int failed_rc = 0;
  double failed_t = 0.0;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  // Reverse order of creation; each handle may be null if the constructor threw part-way.
  // Return codes cannot be acted on in a destructor, so they are deliberately discarded.
  ~Impl() {
    if (mem != nullptr) CVodeFree(&mem);  // does not free nls: it was attached, not owned by CVODE
    if (nls != nullptr) (void)SUNNonlinSolFree(nls);
    if (y != nullptr) N_VDestroy(y);
    if (ctx != nullptr) (void)SUNContext_Free(&ctx);
  }

  std::string with_message(std::string detail) const {
    if (!last_message.empty()) {
      if (!detail.empty()) detail += " ";
      detail += "(" + last_message + ")";
    }
    return detail;
  }

  void check(int flag, const char* function, std::string detail = {}) const {
    if (flag < 0) throw CvodeError(function, flag, with_message(std::move(detail)));
  }

  CvodeStats counters() const {
    CvodeStats s;
    check(CVodeGetNumSteps(mem, &s.steps), "CVodeGetNumSteps");
    check(CVodeGetNumRhsEvals(mem, &s.rhs_evals), "CVodeGetNumRhsEvals");
    check(CVodeGetNumErrTestFails(mem, &s.err_test_fails), "CVodeGetNumErrTestFails");
    check(CVodeGetNumGEvals(mem, &s.root_evals), "CVodeGetNumGEvals");
    return s;
  }

  void record_failure(bool in_roots, int rc, double t) noexcept {
    callback_failed = true;
    failed_in_roots = in_roots;
    failed_rc = rc;
    failed_t = t;
  }

  // Trampolines: translate N_Vector to raw arrays and keep C++ exceptions from unwinding through C.
  static int rhs_tramp(realtype t, N_Vector y, N_Vector ydot, void* data) {
    auto* self = static_cast<Impl*>(data);
    if (self->callback_failed) return -1;  // already fatal: do not let CVODE retry
    int rc = -1;
    try {
      rc = self->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot), self->user);
    } catch (...) {
      self->pending = std::current_exception();
    }
    if (rc < 0) self->record_failure(false, rc, t);
    return rc;
  }

  static int root_tramp(realtype t, N_Vector y, realtype* gout, void* data) {
    auto* self = static_cast<Impl*>(data);
    if (self->callback_failed) return -1;
    int rc = -1;
    try {
      rc = self->roots(t, N_VGetArrayPointer(y), gout, self->user);
    } catch (...) {
      self->pending = std::current_exception();
    }
    if (rc < 0) self->record_failure(true, rc, t);
    return rc;
  }

  // Replaces CVODE's default stderr printer: keep the text for CvodeError instead.
  static void err_handler(int error_code, const char* module, const char* function, char* msg, void* data) {
    auto* self = static_cast<Impl*>(data);
    try {
      self->last_message = std::string(module ? module : "CVODE") + (error_code == CV_WARNING ? " warning" : "") +
                           " in " + (function ? function : "?") + ": " + (msg ? msg : "");
    } catch (...) {
      // Out of memory while recording a message: nothing sensible to do inside a C callback.
    }
  }
};

CvodeSession::CvodeSession(int n, int n_roots, CvodeRhsFn rhs, CvodeRootFn roots, void* user,
                           const CvodeOptions& opt) {
  if (n <= 0) throw CvodeError("CvodeSession", CV_ILL_INPUT, "n must be positive, got " + std::to_string(n));
  if (n_roots < 0)
    throw CvodeError("CvodeSession", CV_ILL_INPUT, "n_roots must be >= 0, got " + std::to_string(n_roots));
  if (rhs == nullptr) throw CvodeError("CvodeSession", CV_ILL_INPUT, "rhs callback is null");
  if (n_roots > 0 && roots == nullptr)
    throw CvodeError("CvodeSession", CV_ILL_INPUT, "roots callback is null but n_roots > 0");
  if (opt.anderson_depth < 0) throw CvodeError("CvodeSession", CV_ILL_INPUT, "anderson_depth must be >= 0");

  // If anything below throws, impl_ (already constructed) frees whatever was created so far.
  impl_ = std::make_unique<Impl>();
  Impl& im = *impl_;
  im.n = n;
  im.n_roots = n_roots;
  im.rhs = rhs;
  im.roots = roots;
  im.user = user;

  // SUNDIALS context (6.x: first argument is the MPI communicator, NULL for serial).
  int flag = SUNContext_Create(nullptr, &im.ctx);
  if (flag != 0) {
    im.ctx = nullptr;
    throw CvodeError("SUNContext_Create", CV_MEM_FAIL, "returned " + std::to_string(flag));
  }

  im.y = N_VNew_Serial(static_cast<sunindextype>(n), im.ctx);
  if (im.y == nullptr) throw CvodeError("N_VNew_Serial", CV_MEM_FAIL, "could not allocate the state vector");
  N_VConst(0.0, im.y);  // placeholder state for CVodeInit; reinit() supplies the real one

  // Adams-Moulton: the flows integrated here are non-stiff, so no Jacobian / linear solver is needed.
  im.mem = CVodeCreate(CV_ADAMS, im.ctx);
  if (im.mem == nullptr) throw CvodeError("CVodeCreate", CV_MEM_FAIL, "could not allocate CVODE memory");

  // Installed first so that every later failure is captured rather than printed.
  im.check(CVodeSetErrHandlerFn(im.mem, &Impl::err_handler, &im), "CVodeSetErrHandlerFn");
  im.check(CVodeInit(im.mem, &Impl::rhs_tramp, 0.0, im.y), "CVodeInit");
  // CVODE's user data is the Impl (stable across moves); the caller's pointer is forwarded from it.
  im.check(CVodeSetUserData(im.mem, &im), "CVodeSetUserData");
  im.check(CVodeSStolerances(im.mem, opt.rtol, opt.atol), "CVodeSStolerances");

  if (n_roots > 0) {
    im.check(CVodeRootInit(im.mem, n_roots, &Impl::root_tramp), "CVodeRootInit");
    // Segments typically restart exactly on an event surface (g == 0 at t0); that is expected here.
    im.check(CVodeSetNoInactiveRootWarn(im.mem), "CVodeSetNoInactiveRootWarn");
  }

  im.check(CVodeSetMaxNumSteps(im.mem, opt.max_steps), "CVodeSetMaxNumSteps");
  if (opt.max_step > 0.0) im.check(CVodeSetMaxStep(im.mem, opt.max_step), "CVodeSetMaxStep");

  im.nls = SUNNonlinSol_FixedPoint(im.y, opt.anderson_depth, im.ctx);
  if (im.nls == nullptr)
    throw CvodeError("SUNNonlinSol_FixedPoint", CV_MEM_FAIL, "could not create the fixed-point solver");
  im.check(CVodeSetNonlinearSolver(im.mem, im.nls), "CVodeSetNonlinearSolver");

  im.root_info.assign(static_cast<std::size_t>(n_roots), 0);
  im.root_dirs.assign(static_cast<std::size_t>(n_roots), 0);
}

CvodeSession::~CvodeSession() = default;
CvodeSession::CvodeSession(CvodeSession&&) noexcept = default;
CvodeSession& CvodeSession::operator=(CvodeSession&&) noexcept = default;

CvodeSession::Impl& CvodeSession::checked_impl(const char* function) const {
  if (!impl_) throw CvodeError(function, CV_MEM_NULL, "session was moved from");
  impl_->last_message.clear();  // only messages from this call belong in its error
  return *impl_;
}

int CvodeSession::size() const noexcept { return impl_ ? impl_->n : 0; }
int CvodeSession::num_roots() const noexcept { return impl_ ? impl_->n_roots : 0; }

void CvodeSession::set_user_data(void* user) {
  // CVodeSetUserData was given the Impl once; swapping the forwarded pointer is all that is needed.
  checked_impl("CVodeSetUserData").user = user;
}

void CvodeSession::set_root_directions(const int* dirs) {
  Impl& im = checked_impl("CVodeSetRootDirection");
  if (im.n_roots == 0) return;  // nothing to filter; CVODE would reject the call without CVodeRootInit
  if (dirs == nullptr) throw CvodeError("CVodeSetRootDirection", CV_ILL_INPUT, "dirs is null");
  std::copy(dirs, dirs + im.n_roots, im.root_dirs.begin());
  im.check(CVodeSetRootDirection(im.mem, im.root_dirs.data()), "CVodeSetRootDirection");
}

void CvodeSession::set_tolerances(double rtol, double atol) {
  Impl& im = checked_impl("CVodeSStolerances");
  im.check(CVodeSStolerances(im.mem, rtol, atol), "CVodeSStolerances");
}

void CvodeSession::reinit(double t0, const double* y0) {
  Impl& im = checked_impl("CVodeReInit");
  if (y0 == nullptr) throw CvodeError("CVodeReInit", CV_ILL_INPUT, "y0 is null");
  // CVodeReInit zeroes CVODE's counters, so bank them first to keep stats() cumulative.
  const CvodeStats before = im.counters();
  std::copy(y0, y0 + im.n, N_VGetArrayPointer(im.y));
  im.check(CVodeReInit(im.mem, t0, im.y), "CVodeReInit", "at t0=" + format_double(t0));
  im.base.steps += before.steps;
  im.base.rhs_evals += before.rhs_evals;
  im.base.err_test_fails += before.err_test_fails;
  im.base.root_evals += before.root_evals;
  std::fill(im.root_info.begin(), im.root_info.end(), 0);
  im.pending = nullptr;
  im.callback_failed = false;
  im.initialized = true;
}

CvodeAdvance CvodeSession::advance(double tout, double* y_out) {
  Impl& im = checked_impl("CVode");
  if (!im.initialized) throw CvodeError("CVode", CV_ILL_INPUT, "reinit() must be called before advance()");
  if (y_out == nullptr) throw CvodeError("CVode", CV_ILL_INPUT, "y_out is null");

  im.pending = nullptr;
  im.callback_failed = false;
  realtype t = 0.0;
  const int flag = CVode(im.mem, tout, im.y, &t, CV_NORMAL);
  if (im.pending) std::rethrow_exception(std::exchange(im.pending, nullptr));
  if (im.callback_failed) {
    // Report the user's fatal return as such, whatever CVODE made of it (see callback_failed).
    const int reported = im.failed_in_roots ? CV_RTFUNC_FAIL : CV_RHSFUNC_FAIL;
    std::string detail = "at t=" + format_double(t) + ": " + (im.failed_in_roots ? "root function" : "right-hand side") +
                         " returned " + std::to_string(im.failed_rc) + " at t=" + format_double(im.failed_t);
    if (flag != reported) detail += " (CVode returned " + flag_name(flag) + ")";
    throw CvodeError("CVode", reported, im.with_message(std::move(detail)));
  }
  im.check(flag, "CVode", "at t=" + format_double(t));

  const double* y = N_VGetArrayPointer(im.y);
  std::copy(y, y + im.n, y_out);

  if (flag == CV_ROOT_RETURN) {
    im.check(CVodeGetRootInfo(im.mem, im.root_info.data()), "CVodeGetRootInfo");
    return {CvodeStop::root, t};
  }
  // Stale root flags from an earlier return would be misleading after reaching tout.
  std::fill(im.root_info.begin(), im.root_info.end(), 0);
  return {CvodeStop::reached_tout, t};
}

const std::vector<int>& CvodeSession::root_info() const noexcept {
  static const std::vector<int> empty;
  return impl_ ? impl_->root_info : empty;
}

CvodeStats CvodeSession::stats() const {
  const Impl& im = checked_impl("CvodeSession::stats");
  const CvodeStats now = im.counters();
  CvodeStats total = im.base;
  total.steps += now.steps;
  total.rhs_evals += now.rhs_evals;
  total.err_test_fails += now.err_test_fails;
  total.root_evals += now.root_evals;
  return total;
}

}  // namespace hybridlearn
