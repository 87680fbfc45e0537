// The Arduino sketch compiled on the host against a stub of the Arduino API (no toolchain for
// the board here): its frames must decode with the host's codec, and it must obey commands,
// limits, the watchdog and the no-echo flag as docs/robot-protocol.md says.
#include <gtest/gtest.h>

#include <vector>

#include "arduino_stub.hpp"
#include "hybridlearn/robot/protocol.hpp"

namespace firmware {
#include "../../examples/scooter/firmware/scooter/scooter.ino"
}  // namespace firmware

namespace {
using namespace hybridlearn::robot;

// Runs the sketch's loop for `ms` milliseconds of its clock; returns the status frames it sent.
std::vector<StatusFrame> run_for(unsigned long ms) {
  std::vector<StatusFrame> out;
  for (unsigned long i = 0; i < ms; ++i) {
    ++arduino_stub::now_ms;
    firmware::loop();
  }
  std::size_t nl;
  while ((nl = arduino_stub::tx.find('\n')) != std::string::npos) {
    const Decoded d = decode(arduino_stub::tx.substr(0, nl + 1));
    arduino_stub::tx.erase(0, nl + 1);
    EXPECT_EQ(d.kind, Decoded::Kind::status) << d.error;
    out.push_back(d.status);
  }
  return out;
}

TEST(Firmware, SpeaksTheHostsProtocol) {
  arduino_stub::now_ms = 0;
  firmware::setup();
  std::vector<StatusFrame> f = run_for(1000);
  ASSERT_EQ(f.size(), 20u);  // 20 Hz
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_EQ(f[i].seq, i);
    EXPECT_EQ(f[i].ts, 50u * (i + 1));
    EXPECT_EQ(f[i].pos1, 0);
    EXPECT_EQ(f[i].dist, 1000);  // 5831 us of echo at 343 m/s
    EXPECT_EQ(f[i].flags, 0);
  }
  // A command: servo 1 at +400 mrad/s, servo 2 at -1000 mrad/s.
  arduino_stub::rx = encode(CommandFrame{7, 19, 400, -1000});
  f = run_for(500);
  ASSERT_EQ(f.size(), 10u);
  EXPECT_EQ(f.back().cmd, 7u);
  EXPECT_EQ(f.back().pos1, 200);   // 0.4 rad/s for 0.5 s
  EXPECT_EQ(f.back().pos2, -500);
  EXPECT_EQ(arduino_stub::servo_us[0], 1500 + 200 * 318 / 1000);
  // Corrupt and over-long lines are ignored; a valid one after them is applied.
  std::string bad = encode(CommandFrame{8, 20, 0, 0});
  bad[3] ^= 1;
  arduino_stub::rx = bad + std::string(300, 'x') + "\n" + encode(CommandFrame{9, 21, 1000, 0});
  f = run_for(400);
  EXPECT_EQ(f.back().cmd, 9u);
  EXPECT_EQ(f.back().pos1, 600);    // the limit is 800: not reached yet
  EXPECT_EQ(f.back().pos2, -500);   // rate 0 now
  f = run_for(100);  // the watchdog (500 ms without a command) has not fired yet ...
  EXPECT_EQ(f.back().pos1, 700);
  EXPECT_EQ(f.back().flags & kFlagServoLimit, 0);
  arduino_stub::rx = encode(CommandFrame{10, 22, 1000, 0});
  f = run_for(400);
  EXPECT_EQ(f.back().pos1, 800);    // clamped at the limit, and flagged
  EXPECT_EQ(f.back().flags & kFlagServoLimit, kFlagServoLimit);
  arduino_stub::rx = encode(CommandFrame{11, 23, -1000, 0});
  f = run_for(1500);  // ... then it fires: the servos stop
  EXPECT_EQ(f.back().pos1, 800 - 500);  // 10 frames of motion in the 500 ms before it fired
  arduino_stub::echo_us = 30000;    // beyond the sensor's timeout
  f = run_for(100);
  EXPECT_EQ(f.back().flags & kFlagNoEcho, kFlagNoEcho);
  EXPECT_EQ(f.back().dist, 0);
}

}  // namespace
