#pragma once
// The constant, stateless description of a hybrid system of the paper's form (1):
//   x = [x_I, x_E],  dx_I/dt = f_I(x_I, u),  dx_E/dt = f_E(x_E, x_I, u),  R = reward rate.
// Like Drake's System / MuJoCo's mjModel it holds no mutable rollout state: all of that lives in
// a LearnerBatch (the Context / mjData). Every method works on a whole batch of lanes stored
// structure-of-arrays, so a trainer makes one virtual call per batch, never per lane per step.
//
// ODE state layout of one lane ("n_ode" components, each a row of `stride` doubles):
//   rows [0, n_I)            x_I
//   rows [n_I, n_I + n_E)    x_E
//   row  n_I + n_E           r, the reward accumulator: dr/dt = R(x, u), so a segment's reward
//                            integral is r(end) - r(start) whatever the integrator.
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

namespace hybridlearn {

struct ReferenceRate {
  std::string name;   // e.g. "sinusoid (12)"
  double rate;        // long-run reward rate of that reference
};

class HybridSystem {
 public:
  HybridSystem(int n_internal, int n_external, int n_input, Eigen::VectorXd lower, Eigen::VectorXd upper);
  virtual ~HybridSystem() = default;
  HybridSystem(const HybridSystem&) = delete;
  HybridSystem& operator=(const HybridSystem&) = delete;

  virtual std::string_view name() const = 0;

  int n_internal() const noexcept { return n_internal_; }
  int n_external() const noexcept { return n_external_; }
  int n_input() const noexcept { return n_input_; }
  int n_state() const noexcept { return n_internal_ + n_external_; }
  int n_ode() const noexcept { return n_state() + 1; }
  int reward_row() const noexcept { return n_state(); }
  const Eigen::VectorXd& lower() const noexcept { return lower_; }  // (n_I) x_Imin
  const Eigen::VectorXd& upper() const noexcept { return upper_; }  // (n_I) x_Imax

  // Per-lane system parameters (e.g. link lengths); rows of `stride` doubles. 0 by default.
  virtual int n_params() const { return 0; }

  // dx/dt for lanes [0, lanes): x (n_ode x stride), u (n_input x stride),
  // params (n_params x stride, may be null when n_params() == 0), dx (n_ode x stride).
  // Lanewise and pure: a lane's dx depends only on its own columns, bit for bit, wherever the
  // lane sits (callers pass whole batches or compacted subsets, and expect the same numbers).
  virtual void flow(int lanes, int stride, const double* x, const double* u, const double* params,
                    double* dx) const = 0;

  // True when f_I(x_I, u) = u: under a constant controller x_I is linear in t, so the first
  // boundary crossing time is exact (no root finding needed for it).
  virtual bool internal_rate_is_input() const { return false; }

  // Closed-form flow under a constant u: x1 = Phi(x0, u, tau) per lane. Only where
  // has_closed_form(); the analytic integrator needs it.
  virtual bool has_closed_form() const { return false; }
  virtual void closed_form(int lanes, int stride, const double* x0, const double* u, const double* params,
                           const double* tau, double* x1) const;

  // Long-run reward rates to report the learned policy against (may be empty).
  virtual std::vector<ReferenceRate> references() const { return {}; }

 private:
  int n_internal_, n_external_, n_input_;
  Eigen::VectorXd lower_, upper_;
};

}  // namespace hybridlearn
