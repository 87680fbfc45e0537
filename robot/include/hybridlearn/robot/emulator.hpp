#pragma once
// A simulated robot that speaks docs/robot-protocol.md on a byte channel (the master side of a
// pty): it steps any hybrid system with n_I = 2 servo angles and m = 2 servo rates (RK4 on its
// batched flow, one lane, angles clamped to the servo limits) and reports x_I - servo_zero as the
// servo positions and x_E row 0 as the distance. Faults can be injected to test the host.
#include <array>
#include <atomic>
#include <memory>
#include <string>

#include <Eigen/Dense>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/robot/serial_port.hpp"

namespace hybridlearn::robot {

// The plant a simulated robot moves: a hybrid system with n_I = 2 servo angles, m = 2 rates and a
// distance (x_E row 0), one lane stepped by classic RK4 on its batched flow, the servos stopped
// at +-servo_limit about servo_zero and at the system's bounds. The emulator drives it with the
// commanded rates; the firmware-in-the-loop harness with the rates of servos following pulses.
class ServoPlant {
 public:
  // x0: the initial [x_I; x_E] (n_state); params: the system's parameters (n_params; empty: 0).
  ServoPlant(std::shared_ptr<const HybridSystem> plant, const Eigen::VectorXd& x0, double servo_limit,
             std::array<double, 2> servo_zero, Eigen::VectorXd params = {});
  void step(const Eigen::Vector2d& u, double h);  // one RK4 step of h seconds at rates u
  double angle(int j) const { return x_[j] - zero_[j]; }   // servo j's angle from its centre
  bool at_limit(int j) const { return x_[j] <= lo_[j] || x_[j] >= hi_[j]; }
  double min_angle(int j) const { return lo_[j] - zero_[j]; }  // servo j's range, from its centre
  double max_angle(int j) const { return hi_[j] - zero_[j]; }
  double distance() const { return x_[2]; }                // x_E row 0
  const Eigen::VectorXd& state() const noexcept { return x_; }  // [x_I; x_E; r]
  const HybridSystem& system() const noexcept { return *sys_; }

 private:
  std::shared_ptr<const HybridSystem> sys_;
  std::array<double, 2> zero_;
  Eigen::VectorXd x_, p_, u_, lo_, hi_;
};

// A registered system as the robot's plant, as `robot-emulator --plant NAME` builds it: the
// system's defaults (the scooter: forward; the emulator reports the distance, the host picks the
// sign to reward) and the servo centres (0 for Brockett; the scooter: the middle of each servo's
// range, where both servos start). Throws ValidationError("--plant", ...) for an unknown name.
struct EmulatedPlant {
  std::shared_ptr<const HybridSystem> system;
  Eigen::VectorXd x0;
  std::array<double, 2> servo_zero{0.0, 0.0};
};
EmulatedPlant make_emulated_plant(const std::string& name);

struct EmulatorOptions {
  double dt = 0.05;             // s of robot time per status frame (the firmware's 20 Hz)
  int substeps = 10;            // RK4 steps per frame
  // 0: lockstep, faster than real time: after each status frame the robot waits (up to
  // lockstep_timeout_ms) for the host's reply, then advances dt. > 0: real time x time_scale.
  double time_scale = 0.0;
  int lockstep_timeout_ms = 1000;
  int connect_timeout_ms = 30000;  // no host within this long: give up
  double watchdog = 0.5;        // s of robot time without a command: servos stop (as the firmware)
  double distance_origin = 0.0; // m added to x_E row 0 in the reported distance
  double servo_limit = 0.8;     // rad: the servos stop at +-this (and at the system's bounds), as the firmware
  // The plant's angle of each servo's centre: reported positions and the +-servo_limit are taken
  // from it (the protocol's 0 = the servo's centre). 0 for plants whose angles are centred already
  // (Brockett); the scooter's servo box centre for the scooter.
  std::array<double, 2> servo_zero{0.0, 0.0};
  // Faults (0: never). Frame numbers count status frames sent, from 1.
  long corrupt_every = 0;       // every N-th frame has a flipped bit (checksum mismatch)
  long bad_reading_every = 0;   // every N-th frame reports "no echo"
  long bad_reading_after = 0;   // every frame after the N-th reports "no echo"
  long go_silent_after = 0;     // after N frames send nothing more (but keep the port open)
  long hang_up_after = 0;       // after N frames close the port
  long max_frames = 0;          // stop after N frames (0: until the host disconnects)
};

struct EmulatorStats {
  long frames = 0, commands = 0, bad_commands = 0, missed_replies = 0;
  double sim_time = 0.0;
  std::string end;  // why serve() returned
};

class RobotEmulator {
 public:
  // x0: the initial [x_I; x_E] (n_state); params: the system's parameters (n_params).
  RobotEmulator(std::shared_ptr<const HybridSystem> plant, Eigen::VectorXd x0, EmulatorOptions options,
                Eigen::VectorXd params = {});
  // Serves one host on `port` until it disconnects, a fault ends the session, max_frames, or
  // `stop` becomes true. Closes the port when it hangs up on purpose.
  EmulatorStats serve(LineChannel& port, const std::atomic<bool>* stop = nullptr);
  const Eigen::VectorXd& state() const noexcept { return plant_.state(); }  // [x_I; x_E; r]

 private:
  EmulatorOptions o_;
  ServoPlant plant_;
  Eigen::Vector2d u_ = Eigen::Vector2d::Zero();
};

}  // namespace hybridlearn::robot
