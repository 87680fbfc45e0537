#pragma once
// A real robot as the learner's plant: a SegmentIntegrator for a 1-lane LearnerBatch whose
// "integration" is the robot itself. run() sends the lane's controller (batch.u = servo rates)
// over the serial link in reply to every status frame, reads the servo positions and the distance
// reading, and detects the first boundary crossing from the guards (g_i crossing zero upward,
// located by linear interpolation between two frames); the crossing (x, t, hit) goes to the
// handler exactly as a simulated one would, so the unchanged Learner drives the robot.
// docs/robot-protocol.md describes the protocol, the timing and the error handling.
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "hybridlearn/core/integrator.hpp"
#include "hybridlearn/robot/protocol.hpp"
#include "hybridlearn/robot/serial_port.hpp"

namespace hybridlearn::robot {

struct RobotPlantOptions {
  int timeout_ms = 500;          // no status frame for this long: resend the command (a retry)
  int retries = 3;               // timeouts in a row before LinkError ("silent robot")
  int startup_timeout_ms = 3000; // the first status frame (an Arduino resets when the port opens)
  int max_errors = 10;           // corrupt frames, or bad readings, in a row before LinkError
  // rad: the robot's servos stop at +-servo_reach about their centres (the firmware's LIMIT_MRAD,
  // the emulator's --servo-limit). A reported angle between the learner's box and that reach is a
  // real position (a boundary overshot by a frame or more), handled by the hit rule, not skipped;
  // only angles beyond the reach (or the box, if wider) by more than servo_tolerance are bad readings.
  double servo_reach = 0.8;
  double servo_tolerance = 0.05;
  double distance_min = -1e300, distance_max = 1e300;  // m: readings outside are bad readings
  double rate_window = 0.2;      // s: the external rate at a hit is the slope over this much of the past
  std::function<void(const std::string&)> log;  // retries and skips; default: stderr
  const std::atomic<bool>* interrupted = nullptr;  // set (e.g. by SIGINT): run() ends with LinkError
};

struct LinkStats {
  long frames = 0;        // good status frames used
  long corrupt = 0;       // lines dropped: checksum, malformed, too long
  long lost = 0;          // status frames missing from the sequence
  long stale = 0;         // repeated or older sequence numbers
  long bad_readings = 0;  // out-of-range or flagged readings skipped
  long timeouts = 0;      // retries after a silent period
  long commands = 0;      // command frames sent
};

class RobotPlant final : public SegmentIntegrator {
 public:
  // `link` must outlive the plant.
  explicit RobotPlant(LineChannel& link, RobotPlantOptions options = {});
  ~RobotPlant() override;
  std::string_view name() const override { return "robot"; }
  // Sends a stop command and waits for the first good status frame. run() calls it when needed.
  const StatusFrame& connect();
  // Connects if needed and re-anchors lane 0 of a 1-lane RobotSystem batch to the robot: x_I and
  // x_E from the robot's last report; time and the reward accumulator go on from the batch's own
  // values (so a resumed state continues where it stopped; what the robot did while no one
  // listened does not count). run() calls it; call it before Learner::start so the first
  // decision sees where the servos really are.
  void anchor(LearnerBatch& batch);
  // Servo angles [rad] and distance [m] of the last good frame.
  double angle(int servo) const;
  double distance() const;
  // Needs a 1-lane batch of a RobotSystem. Re-anchors the lane to the robot (x_I and x_E from the
  // robot's report; t and the reward accumulator continue from the batch, so a resumed state
  // goes on where it stopped), then runs until the lane is done or failed. Throws LinkError
  // when the link fails; the batch then holds the state so far (save it and resume).
  void run(LearnerBatch& batch, HitHandler& handler) override;
  // Best-effort "rates 0" to the robot (never throws).
  void stop() noexcept;
  const LinkStats& stats() const noexcept { return stats_; }

 private:
  struct Sample {
    double t = 0, x1 = 0, x2 = 0, d = 0, r = 0;
  };
  enum class Got { frame, bad, timeout };
  Got receive(int timeout_ms);            // one line or a timeout; counts and logs
  bool reading_ok(const StatusFrame& f, std::string& why) const;
  void send(std::int32_t rate1, std::int32_t rate2);
  void note(long count, const std::string& what);
  Sample sample_of(const StatusFrame& f) const;
  void write(LearnerBatch& b, const Sample& s) const;

  LineChannel& link_;
  RobotPlantOptions o_;
  LinkStats stats_;
  bool connected_ = false;
  StatusFrame last_{};       // last good status frame
  std::uint32_t seq_ = 0;    // next command seq
  std::uint32_t last_seq_ = 0;  // last status seq received with a good checksum
  double lower_ = -1e300, upper_ = 1e300;
  int consecutive_corrupt_ = 0, consecutive_bad_ = 0;
  long skipped_since_good_ = 0;  // corrupt lines since the last status received (not also counted as lost)
  // time and distance anchoring (set by run())
  double t_base_ = 0, ms_since_anchor_ = 0, r_base_ = 0, d_anchor_ = 0;
  int direction_ = 1;
  std::vector<Sample> recent_;  // the last frames, for the external rate
};

}  // namespace hybridlearn::robot
