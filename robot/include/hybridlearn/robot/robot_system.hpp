#pragma once
// The host's model of a two-servo robot (paper Section IV-D) for the learner: x_I = the two servo
// angles [rad] moved by commanded rates (f_I = u, exact for position-controlled servos within
// their speed), x_E = the distance reading [m]. Nothing is known about how the body moves, so the
// external rate is whatever the robot plant last measured: the plant writes it into the lane's
// one system parameter (dx_E/dt [m/s]) before each hit, and the learner's boundary-step probe
// (dR = R dp / (d.f_I)) uses it through flow() like any other system's rate.
#include <cstdint>
#include <memory>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"

namespace hybridlearn::robot {

class RobotSystem final : public HybridSystem {
 public:
  // Servo angles in [lower, upper] (both servos); reward rate = direction * d(distance)/dt
  // (+1: the reading grows when the robot makes progress, -1: it shrinks, e.g. facing a wall).
  RobotSystem(double lower, double upper, int direction);
  std::string_view name() const override { return "robot"; }
  int n_params() const override { return 1; }
  void flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const override;
  bool internal_rate_is_input() const override { return true; }
  int direction() const noexcept { return direction_; }

 private:
  int direction_;
};

struct RobotSetup {
  double servo_min = -0.8, servo_max = 0.8;  // rad, both servos (0 = the servo's centre)
  double speed = 1.0;                        // rad/s of a moving servo
  int boundaries = 4;                        // eta (regular polygon of normals, as Brockett)
  int controllers = 8;                       // k: 8 = the paper's set; a larger multiple of 8 = random directions
  double offset_min_fraction = 0.05;         // boundaries stay this fraction of the half-range from the centre
  int direction = +1;
};

// The paper's k = 8 controllers (each servo +speed, -speed or still, not both still; or, for
// k = 16, 24, ..., k / 8 random directions of length `speed` from each eighth of the circle, as
// Brockett's set-up draws them), eta
// boundaries with normals at 2 pi i / eta about the middle of the servo range, offsets drawn from
// `seed` (RngStream::instance) as for Brockett. The initial state is the centre (the plant
// replaces it with the robot's reported position). Throws ValidationError naming the option.
LearningProblem make_robot_problem(const RobotSetup& setup, std::uint64_t seed, std::shared_ptr<const RobotSystem> system);

// The robot's learner defaults (applied after the mode, before explicit keys): a real robot's
// budget is minutes, not hours, and a segment of 30 s without a crossing means a stuck servo.
LearnerParams robot_learner_params(LearnerParams p);
std::string robot_learner_defaults_text();  // the same in words, for --help

}  // namespace hybridlearn::robot
