// End to end without hardware: the learner drives the emulated robot through a pseudo-terminal
// (emulator on a thread on the master side, the robot plant on the slave), with faults injected.
#include "hybridlearn/robot/robot_plant.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <sstream>
#include <thread>

#include "hybridlearn/core/batch_io.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/robot/emulator.hpp"
#include "hybridlearn/robot/robot_system.hpp"
#include "test_util.hpp"

namespace hybridlearn::robot {
namespace {

LearnerParams robot_params(long max_hits) {
  LearnerParams p;
  p.max_hits = max_hits;
  p.post_convergence_hits = 100;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 100;
  p.max_segment_time = 30.0;
  return p;
}

// The servo range of the stand-in plant (Brockett's box) and k = 32 random directions: with the
// paper's 8 axis/diagonal controllers Brockett's learner settles on back-and-forth 2-cycles, which
// sweep no area (greedy rate exactly 0), so they would not show that learning happened.
RobotSetup brockett_like() {
  RobotSetup s;
  s.servo_min = -1.0;
  s.servo_max = 1.0;
  s.controllers = 32;
  return s;
}

LearnerBatch robot_batch(std::uint64_t seed = 3, long max_hits = 300) {
  static auto sys = std::make_shared<const RobotSystem>(-1.0, 1.0, +1);
  return LearnerBatch({make_robot_problem(brockett_like(), seed, sys)}, {robot_params(max_hits)}, {seed});
}

// The emulated robot (Brockett's system as the stand-in plant) serving one pty on a thread.
class EmulatedRobot {
 public:
  explicit EmulatedRobot(EmulatorOptions o) : pty_(open_pty()) {
    o.servo_limit = 1.0;  // Brockett's box, as the host's RobotSetup here
    thread_ = std::thread([this, o] {
      RobotEmulator emu(testing::brockett(), Eigen::Vector3d::Zero(), o);
      stats_ = emu.serve(pty_.master, &stop_);
    });
  }
  ~EmulatedRobot() { finish(); }
  const std::string& path() const { return pty_.slave_path; }
  const EmulatorStats& finish() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    return stats_;
  }

 private:
  Pty pty_;
  std::atomic<bool> stop_{false};
  EmulatorStats stats_;
  std::thread thread_;
};

RobotPlantOptions quick() {
  RobotPlantOptions o;
  o.timeout_ms = 100;
  o.retries = 2;
  o.startup_timeout_ms = 2000;
  o.log = [](const std::string&) {};
  return o;
}

struct Outcome {
  LinkStats link;
  EmulatorStats emu;
  std::string error;  // LinkError's message, empty when the run ended normally
};

// Connects, starts the learner unless `resumed`, runs; the port closes before the emulator stops.
Outcome drive(LearnerBatch& b, EmulatorOptions eo, bool resumed = false) {
  EmulatedRobot robot(eo);
  Outcome out;
  {
    LineChannel port = open_serial(robot.path(), 57600);
    RobotPlant plant(port, quick());
    Learner learner;
    try {
      plant.anchor(b);
      if (!resumed) learner.start(b);
      plant.run(b, learner);
    } catch (const LinkError& e) {
      out.error = e.what();
    }
    out.link = plant.stats();
  }
  out.emu = robot.finish();
  return out;
}

TEST(RobotPlant, LearnsThroughThePtyAgainstTheEmulator) {
  LearnerBatch b = robot_batch(3, 1000);
  const Outcome o = drive(b, {});
  ASSERT_EQ(o.error, "");
  const LaneResult& r = b.results[0];
  ASSERT_FALSE(r.failed()) << r.failure;
  EXPECT_EQ(b.phase[0], LanePhase::done);
  EXPECT_GE(r.learning_hits, 300);  // hundreds of boundary hits over the link
  EXPECT_EQ(o.link.corrupt + o.link.lost + o.link.stale + o.link.bad_readings + o.link.timeouts, 0);
  EXPECT_EQ(o.emu.missed_replies, 0) << "the host answers every status frame";
  // The host saw every frame the emulator sent (but perhaps the one after its final stop command).
  EXPECT_GE(o.emu.frames, o.link.frames);
  EXPECT_LE(o.emu.frames, o.link.frames + 1);
  // Robot time: one frame per 50 ms; the last hit lies within the last frame interval.
  const double t_last = 0.05 * static_cast<double>(o.link.frames - 1);
  EXPECT_LE(b.t[0], t_last + 1e-9);
  EXPECT_GT(b.t[0], t_last - 0.05);
  // It learned to make progress (Brockett's x_E grows along counter-clockwise loops): a policy
  // of random or back-and-forth moves scores about 0. The same problem learned on the exact
  // analytic segments, for scale:
  AnalyticIntegrator exact;
  LearningProblem p = make_robot_problem(brockett_like(), 3, std::make_shared<const RobotSystem>(-1.0, 1.0, +1));
  p.system = testing::brockett();
  p.params.resize(0);
  LearnerBatch ref({p}, {robot_params(1000)}, {3});
  train(ref, exact);
  std::printf("greedy rate through the robot link %.4f after %ld hits (%ld frames); analytic %.4f after %ld hits\n",
              r.greedy_rate, r.learning_hits, o.link.frames, ref.results[0].greedy_rate, ref.results[0].learning_hits);
  EXPECT_GT(r.greedy_rate, 0.15);
}

TEST(RobotPlant, LockstepRunsAreReproducible) {
  LearnerBatch a = robot_batch(), b = robot_batch();
  ASSERT_EQ(drive(a, {}).error, "");
  ASSERT_EQ(drive(b, {}).error, "");
  EXPECT_EQ(std::memcmp(a.q.data(), b.q.data(), a.q.size() * sizeof(double)), 0);
  EXPECT_EQ(a.results[0].greedy_rate, b.results[0].greedy_rate);
}

TEST(RobotPlant, CorruptFramesAreCountedAndSkipped) {
  EmulatorOptions eo;
  eo.corrupt_every = 7;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  ASSERT_EQ(o.error, "");
  EXPECT_EQ(b.phase[0], LanePhase::done);
  const long sent_corrupt = o.emu.frames / 7;
  EXPECT_GE(o.link.corrupt, sent_corrupt - 1);  // the emulator's last frame may go unread
  EXPECT_LE(o.link.corrupt, sent_corrupt);
  EXPECT_EQ(o.link.lost, 0) << "a corrupt frame is not also counted as lost";
  EXPECT_EQ(o.emu.missed_replies, 0) << "corrupt lines are answered too";
}

TEST(RobotPlant, OccasionalBadReadingsAreCountedAndSkipped) {
  EmulatorOptions eo;
  eo.bad_reading_every = 9;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  ASSERT_EQ(o.error, "");
  EXPECT_EQ(b.phase[0], LanePhase::done);
  EXPECT_GE(o.link.bad_readings, o.emu.frames / 9 - 1);
  EXPECT_LE(o.link.bad_readings, o.emu.frames / 9);
  EXPECT_EQ(o.link.lost, 0);
}

TEST(RobotPlant, ASilentRobotIsAClearErrorAndTheStateResumes) {
  EmulatorOptions eo;
  eo.go_silent_after = 400;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  EXPECT_NE(o.error.find("robot silent"), std::string::npos) << o.error;
  EXPECT_EQ(o.link.timeouts, 3);  // 2 retries, then the error
  const long hits = b.hits[0];
  const double t = b.t[0];
  EXPECT_GT(hits, 5);
  EXPECT_EQ(b.phase[0], LanePhase::learning);

  std::stringstream file;
  save_batch_state(b, file);
  LearnerBatch resumed = robot_batch();
  load_batch_state(resumed, file, "state");
  EXPECT_EQ(resumed.hits[0], hits);
  const Outcome o2 = drive(resumed, {}, true);  // a fresh robot session
  ASSERT_EQ(o2.error, "");
  EXPECT_EQ(resumed.phase[0], LanePhase::done);
  EXPECT_GE(resumed.results[0].learning_hits, 300);
  // Robot time went on from the saved state: the second session's frames were added to it.
  const double t_last = t + 0.05 * static_cast<double>(o2.link.frames - 1);
  EXPECT_LE(resumed.t[0], t_last + 1e-9);
  EXPECT_GT(resumed.t[0], t_last - 0.05);
}

TEST(RobotPlant, AHangUpIsAClearError) {
  EmulatorOptions eo;
  eo.hang_up_after = 120;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  EXPECT_NE(o.error.find("closed"), std::string::npos) << o.error;
  EXPECT_NE(o.error.find("robot disconnected"), std::string::npos) << o.error;
  EXPECT_EQ(o.link.frames, 120);
}

TEST(RobotPlant, AStuckSensorIsAClearError) {
  EmulatorOptions eo;
  eo.bad_reading_after = 100;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  EXPECT_NE(o.error.find("11 bad readings in a row (last: the distance sensor reported no echo)"), std::string::npos)
      << o.error;
  EXPECT_EQ(o.link.frames, 100);
}

TEST(RobotPlant, ALinkThatOnlyGivesGarbageIsAClearError) {
  EmulatorOptions eo;
  eo.corrupt_every = 1;
  LearnerBatch b = robot_batch();
  const Outcome o = drive(b, eo);
  EXPECT_NE(o.error.find("11 corrupt frames in a row"), std::string::npos) << o.error;
  EXPECT_NE(o.error.find("wrong --baud?"), std::string::npos);
}

TEST(RobotPlant, NoRobotAtAllIsAStartupTimeout) {
  Pty pty = open_pty();  // nobody serves the master
  LineChannel port = open_serial(pty.slave_path, 57600);
  RobotPlantOptions o = quick();
  o.startup_timeout_ms = 300;
  RobotPlant plant(port, o);
  try {
    plant.connect();
    FAIL() << "connected to nobody";
  } catch (const LinkError& e) {
    EXPECT_NE(std::string(e.what()).find("no status frame from " + pty.slave_path + " within 0.3 s of connecting"),
              std::string::npos)
        << e.what();
  }
  // The hello and the startup retries were sent, one per silent period.
  std::string line;
  ASSERT_EQ(pty.master.read_line(100, line), LineChannel::Read::line);
  const Decoded d = decode(line);
  ASSERT_EQ(d.kind, Decoded::Kind::command);
  EXPECT_EQ(d.command, (CommandFrame{0, 0, 0, 0}));
}

}  // namespace
}  // namespace hybridlearn::robot

namespace hybridlearn::robot {
namespace {

// A robot that repeats one frame forever (a stuck sequence counter) must end in an error too.
TEST(RobotPlant, ARepeatingRobotIsAClearError) {
  Pty pty = open_pty();
  std::atomic<bool> stop{false};
  std::thread robot([&] {
    std::string line;
    const std::string frame = encode(StatusFrame{5, 100, 0, 0, 0, 0, 0});
    while (!stop) {
      const auto r = pty.master.read_line(50, line);
      if (r == LineChannel::Read::closed) break;
      if (r == LineChannel::Read::line && !pty.master.write_all(frame, 100)) break;
    }
  });
  LearnerBatch b = robot_batch();
  std::string error;
  {
    LineChannel port = open_serial(pty.slave_path, 57600);
    RobotPlant plant(port, quick());
    Learner learner;
    try {
      plant.anchor(b);
      learner.start(b);
      plant.run(b, learner);
    } catch (const LinkError& e) {
      error = e.what();
    }
    EXPECT_EQ(plant.stats().stale, 11);
  }
  stop = true;
  robot.join();
  EXPECT_NE(error.find("11 bad readings in a row (last: status frame 5 repeated or out of order)"), std::string::npos)
      << error;
}

}  // namespace
}  // namespace hybridlearn::robot
