#include "hybridlearn/robot/robot_system.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/brockett.hpp"

namespace hybridlearn::robot {

RobotSystem::RobotSystem(double lower, double upper, int direction)
    : HybridSystem(2, 1, 2, Eigen::Vector2d(lower, lower), Eigen::Vector2d(upper, upper)), direction_(direction) {
  if (!(std::isfinite(lower) && std::isfinite(upper) && lower < upper))
    throw ValidationError("--servo-min/--servo-max", "need finite limits with min < max");
  if (direction != 1 && direction != -1) throw ValidationError("--direction", "must be +1 or -1");
}

void RobotSystem::flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const {
  (void)x;
  for (int l = 0; l < lanes; ++l) {
    const double v = params ? params[l] : 0.0;
    dx[l] = u[l];
    dx[stride + l] = u[stride + l];
    dx[2 * stride + l] = v;
    dx[3 * stride + l] = direction_ * v;
  }
}

LearningProblem make_robot_problem(const RobotSetup& s, std::uint64_t seed, std::shared_ptr<const RobotSystem> system) {
  if (!(s.speed > 0.0 && std::isfinite(s.speed))) throw ValidationError("--speed", "must be finite and > 0");
  if (s.boundaries < 3) throw ValidationError("--boundaries", "x_I is 2-D, so eta must be at least 3");
  const double half = 0.5 * (s.servo_max - s.servo_min), mid = 0.5 * (s.servo_max + s.servo_min);
  const double hmax = half * brockett_max_offset(s.boundaries), hmin = s.offset_min_fraction * half;
  LearningProblem p;
  p.system = std::move(system);
  if (s.controllers < 8 || s.controllers % 8 != 0)
    throw ValidationError("--controllers", "k must be 8 (the paper's set) or a larger multiple of 8, got " + std::to_string(s.controllers));
  Rng rng(seed, RngStream::instance);
  p.controllers.inputs.resize(s.controllers, 2);
  if (s.controllers == 8) {
    int a = 0;
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        if (i != 0 || j != 0) {
          p.controllers.inputs(a, 0) = i * s.speed;
          p.controllers.inputs(a, 1) = j * s.speed;
          ++a;
        }
  } else {
    for (int a = 0; a < s.controllers; ++a) {
      const double angle = (a % 8 + rng.uniform()) * std::numbers::pi / 4.0;
      p.controllers.inputs(a, 0) = s.speed * std::cos(angle);
      p.controllers.inputs(a, 1) = s.speed * std::sin(angle);
    }
  }
  p.boundaries = BoundarySet::regular_polygon(s.boundaries, Eigen::Vector2d(mid, mid), hmin, hmax);
  for (int i = 0; i < s.boundaries; ++i) p.boundaries.offsets[i] = std::max(hmin, rng.uniform(0.0, hmax));
  p.initial_state = Eigen::Vector3d(mid, mid, 0.0);
  p.params = Eigen::VectorXd::Zero(1);
  return p;
}

LearnerParams robot_learner_params(LearnerParams p) {
  p.max_hits = 2000;
  p.post_convergence_hits = 200;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 200;
  p.max_segment_time = 30.0;
  return p;
}

std::string robot_learner_defaults_text() {
  const LearnerParams p = robot_learner_params(LearnerParams{});
  return "max_hits " + std::to_string(p.max_hits) + ", post_convergence_hits " + std::to_string(p.post_convergence_hits) +
         ", eval_burn_in_hits " + std::to_string(p.eval_burn_in_hits) + ", eval_hits " + std::to_string(p.eval_hits) +
         ", max_segment_time " + std::to_string(static_cast<int>(p.max_segment_time));
}

}  // namespace hybridlearn::robot
