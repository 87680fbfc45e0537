#pragma once
// RAII wrapper around one SUNDIALS CVODE memory (Adams-Moulton + fixed-point nonlinear solver).
// The header is deliberately free of SUNDIALS includes so that callers do not inherit them.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace hybridlearn {

// Thrown for any CVODE failure; what() names the CVODE function and its flag name, e.g.
// "CVode failed: CV_TOO_MUCH_WORK (flag -1) at t=0.5".
class CvodeError : public std::runtime_error {
 public:
  CvodeError(const std::string& function, int flag, const std::string& detail);
  int flag() const noexcept;
  const std::string& function() const noexcept;
  const std::string& detail() const noexcept;

 private:
  std::string function_;
  int flag_;
  std::string detail_;
};

struct CvodeOptions {
  double rtol = 1e-8;
  double atol = 1e-10;
  long max_steps = 100000;  // CVodeSetMaxNumSteps
  int anderson_depth = 0;   // fixed-point acceleration depth m
  double max_step = 0.0;    // CVodeSetMaxStep when > 0
};

// Right-hand side and root callbacks on raw arrays: return 0 on success, > 0 recoverable, < 0 fatal.
// A fatal return makes advance() throw CvodeError with CV_RHSFUNC_FAIL (CV_RTFUNC_FAIL for the root
// function). A C++ exception thrown from a callback is caught before it can cross the C library, turned
// into a fatal return, and rethrown from advance().
using CvodeRhsFn = int (*)(double t, const double* y, double* ydot, void* user);
using CvodeRootFn = int (*)(double t, const double* y, double* g, void* user);

struct CvodeStats {
  long steps = 0, rhs_evals = 0, err_test_fails = 0, root_evals = 0;
};

enum class CvodeStop { root, reached_tout };

struct CvodeAdvance {
  CvodeStop reason;
  double t;
};

// One CVODE memory: Adams-Moulton with the fixed-point nonlinear solver (these flows are non-stiff),
// n states, n_roots root functions. Created once and reused across segments with reinit() (CVodeReInit
// allocates nothing). reinit() must be called before the first advance().
// A moved-from session may only be destroyed or assigned to; other calls throw CvodeError(CV_MEM_NULL).
class CvodeSession {
 public:
  CvodeSession(int n, int n_roots, CvodeRhsFn rhs, CvodeRootFn roots, void* user, const CvodeOptions& opt);
  ~CvodeSession();
  CvodeSession(const CvodeSession&) = delete;
  CvodeSession& operator=(const CvodeSession&) = delete;
  CvodeSession(CvodeSession&&) noexcept;
  CvodeSession& operator=(CvodeSession&&) noexcept;

  int size() const noexcept;       // 0 for a moved-from session
  int num_roots() const noexcept;  // 0 for a moved-from session

  void set_user_data(void* user);                 // CVodeSetUserData
  void set_root_directions(const int* dirs);      // n_roots entries; +1 = only upward crossings
  void set_tolerances(double rtol, double atol);  // CVodeSStolerances
  void reinit(double t0, const double* y0);       // CVodeReInit (y0 has n entries)

  // Integrates towards tout (CV_NORMAL) and copies the state into y_out (n entries). Returns at a root
  // (CV_ROOT_RETURN) or at tout. Throws CvodeError on any negative flag.
  CvodeAdvance advance(double tout, double* y_out);

  // After a root return: root_info()[i] is +1/-1 for roots found (direction), 0 otherwise
  // (CVodeGetRootInfo). All zeros after a return at tout.
  const std::vector<int>& root_info() const noexcept;

  CvodeStats stats() const;  // counters since construction (cumulative over reinit)

 private:
  struct Impl;
  // Heap-allocated so the pointer handed to CVODE as user data / error-handler data stays valid
  // when the session object itself is moved.
  std::unique_ptr<Impl> impl_;

  Impl& checked_impl(const char* function) const;
};

}  // namespace hybridlearn
