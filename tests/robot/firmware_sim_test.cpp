// The real firmware (scripts/build-firmware's ELF) on simavr's ATmega328P (firmware_sim/), with
// this test as the host on the pty. Every assertion is in simulated time (the chip's cycles), so
// a loaded machine cannot change the outcome.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <thread>

#include "avr_loop.hpp"
#include "hybridlearn/robot/protocol.hpp"
#include "hybridlearn/robot/serial_port.hpp"

namespace {
using namespace hybridlearn;
using namespace hybridlearn::robot;
using firmware_sim::SimOptions;
using firmware_sim::SimStats;

// The firmware's constants (examples/scooter/firmware/scooter/scooter.ino).
constexpr long kPeriodMs = 50, kWatchdogMs = 500, kUsCentre = 1500, kUsPerRad = 318;

SimOptions options() {
  SimOptions o;
  o.elf = HYBRIDLEARN_FIRMWARE_ELF;
  o.connect_timeout_ms = 20000;
  return o;
}

std::string command(std::uint32_t seq, std::int32_t r1, std::int32_t r2) { return encode(CommandFrame{seq, 0, r1, r2}); }

// The firmware on a thread until max_sim_time; the test talks to it through `host`.
class Chip {
 public:
  explicit Chip(SimOptions o) : pty_(open_pty()), sim_(std::move(o)) {
    host = open_serial(pty_.slave_path, 57600);
    host.write_all(command(0, 0, 0), 500);  // the hello (a stop), as the host sends: the chip starts
    thread_ = std::thread([this] {
      stats_ = sim_.serve(pty_.master, &stop_);
      finished_ = true;
    });
  }
  ~Chip() { finish(); }
  // Reads status frames (answering each with `reply`, if given) until the simulation ends.
  template <class Reply>
  void talk(Reply reply) {
    for (std::string line; !finished_;) {
      const LineChannel::Read r = host.read_line(200, line);
      if (r == LineChannel::Read::closed) break;
      if (r != LineChannel::Read::line) continue;
      const Decoded d = decode(line + "\n");
      if (d.kind == Decoded::Kind::status) reply(d.status);
    }
  }
  const SimStats& finish() {
    if (thread_.joinable()) thread_.join();
    return stats_;
  }
  LineChannel host;

 private:
  Pty pty_;
  firmware_sim::FirmwareSim sim_;
  std::atomic<bool> stop_{false}, finished_{false};
  SimStats stats_;
  std::thread thread_;
};


// The pulse width (us) the firmware writes for a target of `mrad`: its integer arithmetic, then
// OCR1x = 2 us, and a pulse of OCR1x + 1 timer ticks of 0.5 us.
double width_for(long mrad) { return static_cast<double>(kUsCentre + mrad * kUsPerRad / 1000) + 0.5; }

TEST(FirmwareInTheLoop, WatchdogStopsTheServos) {
  SimOptions o = options();
  o.lockstep_timeout_ms = 0;  // free-running: a silent host is silent in simulated time too
  o.max_sim_time = 2.0;
  Chip chip(o);
  bool sent = false;
  chip.talk([&](const StatusFrame&) {  // one command after the first frame, then silence
    if (!sent) sent = chip.host.write_all(command(1, 400, -400), 500);
  });
  const SimStats& st = chip.finish();
  ASSERT_TRUE(sent);
  ASSERT_EQ(st.deliveries.size(), 2u);  // the hello, the command
  ASSERT_EQ(st.deliveries[1].seq, 1);
  const double t_cmd = st.deliveries[1].t_done;
  // 50 Hz servo pulses on both pins, the whole time.
  EXPECT_NEAR(st.pulse_count[0] / st.sim_time, 50.0, 1.0);
  EXPECT_EQ(st.pulse_count[0], st.pulse_count[1]);
  // The servos move for 500 ms after the command, 20 mrad per 50 ms period, then hold.
  double last_change[2] = {0, 0}, final_width[2] = {0, 0};
  for (const auto& c : st.pulses) {
    last_change[c.servo] = c.t;
    final_width[c.servo] = c.width_us;
  }
  for (int j = 0; j < 2; ++j) {
    const double moving = last_change[j] - t_cmd;
    EXPECT_GT(moving, (kWatchdogMs - kPeriodMs) / 1000.0) << "servo " << j;
    EXPECT_LT(moving, (kWatchdogMs + kPeriodMs) / 1000.0) << "servo " << j;  // + a frame and a 20 ms PWM period
    EXPECT_LT(last_change[j], st.sim_time - 1.0) << "the servo moved again: no watchdog";
  }
  const long periods = std::lround((final_width[0] - 0.5 - kUsCentre) * 1000.0 / kUsPerRad / 20.0);
  EXPECT_TRUE(periods >= 9 && periods <= 11) << periods;  // 500 ms / 50 ms (millis() ticks are 1.024 ms)
  EXPECT_DOUBLE_EQ(final_width[0], width_for(20 * periods));
  EXPECT_DOUBLE_EQ(final_width[1], width_for(-20 * periods));
}

TEST(FirmwareInTheLoop, DistanceFromTheEchoAndNoEchoSetsFlagBit0) {
  SimOptions o = options();
  o.no_echo_after = 20;
  o.max_sim_time = 2.1;
  Chip chip(o);
  std::uint32_t seq = 0;
  chip.talk([&](const StatusFrame&) { chip.host.write_all(command(++seq, 0, 0), 500); });
  const SimStats& st = chip.finish();
  ASSERT_GE(st.status.size(), 40u);
  for (std::size_t i = 0; i < st.status.size(); ++i) {
    const auto& s = st.status[i];
    ASSERT_TRUE(s.decoded) << i;
    if (i < 20) {
      // The echo of a wall 1 m away, timed by pulseIn at 16 MHz: within 1 % (+ the mm rounding).
      ASSERT_GT(s.true_mm, 0.0) << i;
      EXPECT_EQ(s.flags & kFlagNoEcho, 0) << i;
      EXPECT_NEAR(static_cast<double>(s.dist_mm), s.true_mm, 0.01 * s.true_mm + 1.0) << i;
    } else {
      EXPECT_EQ(s.flags & kFlagNoEcho, kFlagNoEcho) << i;
      EXPECT_EQ(s.dist_mm, 0) << i;
    }
  }
}

// The line saturated with back-to-back command frames (16-18 bytes each at 57600 baud, one per
// 3 ms): each status frame's cmd must be the last frame that reached the chip before the
// trigger pulse (the firmware reads the line at the start of its period, then blocks in pulseIn).
struct Flood {
  long checked = 0, wrong = 0;
};
Flood flood(SimOptions o, std::uint32_t frames) {
  o.lockstep_timeout_ms = 0;
  o.max_sim_time = 0.1 + frames * 18 * 10.0 / 57600.0 + 0.3;
  Chip chip(o);
  bool sent = false;
  chip.talk([&](const StatusFrame&) {
    if (sent) return;
    std::string burst;
    for (std::uint32_t i = 1; i <= frames; ++i) burst += command(i, static_cast<std::int32_t>(i % 7), 0);
    sent = chip.host.write_all(burst, 5000);
  });
  const SimStats& st = chip.finish();
  EXPECT_TRUE(sent);
  EXPECT_EQ(st.line_errors, 0);
  Flood f;
  const double t_end = st.deliveries.empty() ? 0.0 : st.deliveries.back().t_done;
  for (const auto& s : st.status) {
    if (!s.decoded || s.t_trigger > t_end || s.cmd <= 0) continue;
    long want = -1;
    bool ambiguous = false;
    for (const auto& d : st.deliveries) {
      if (d.t_done < s.t_trigger - 3e-4) want = d.seq >= 0 ? d.seq : want;
      else if (d.t_done <= s.t_trigger) ambiguous = true;  // its '\n' arrived just as the period began
    }
    if (ambiguous || want < 0) continue;
    ++f.checked;
    if (s.cmd != want) ++f.wrong;
  }
  return f;
}

TEST(FirmwareInTheLoop, BackToBackFramesAtTheChipsBaudRate) {
  // The chip's UART at 57142.9 baud (U2X0, UBRR0 = 34), the host's at 57600: -0.79 %, and the
  // line model (each bit sampled in its middle at the receiver's rate) decodes every byte.
  SimOptions o = options();
  Flood f = flood(o, 600);
  EXPECT_GE(f.checked, 15);
  EXPECT_EQ(f.wrong, 0) << "frames lost or garbled with the echo of 1 m (pulseIn blocks 6 ms: 36 bytes < 63)";
}

// A burst of command frames held until the sensor's trigger, so it arrives while the firmware
// blocks in pulseIn (the wall 3.9 m away: a 23 ms echo, 130 byte times): the firmware reads its
// 64-byte ring buffer (63 bytes usable) only afterwards. Returns the highest burst seq it applied.
long burst_during_pulse_in(int frames, std::size_t& bytes) {
  SimOptions o = options();
  o.reply_at_trigger = true;
  o.distance_origin = 3.9;
  o.max_sim_time = 0.6;
  Chip chip(o);
  std::string burst;
  for (int i = 1; i <= frames; ++i) burst += command(static_cast<std::uint32_t>(100 + i), 10 * i, 0);
  bytes = burst.size();
  long frame = 0, applied = 0;
  std::uint32_t seq = 0;
  chip.talk([&](const StatusFrame& f) {
    if (f.cmd > 100) applied = std::max(applied, static_cast<long>(f.cmd) - 100);
    chip.host.write_all(++frame == 3 ? burst : command(++seq, 0, 0), 500);
  });
  chip.finish();
  return applied;
}

TEST(FirmwareInTheLoop, ReceiveBufferHoldsWhatArrivesDuringPulseIn) {
  std::size_t bytes = 0;
  EXPECT_EQ(burst_during_pulse_in(3, bytes), 3);  // all of it applied: the last frame's rates
  EXPECT_LE(bytes, 63u);
}

TEST(FirmwareInTheLoop, ReceiveBufferOverflowLosesTheTailOnly) {
  // 6 frames, 96 bytes in 16.7 ms: the buffer keeps the first 63 bytes (3 whole frames); the rest
  // is dropped, and the torn 4th frame is skipped (its '\n' is lost: it merges with the next line,
  // whose '$' starts the frame that counts).
  std::size_t bytes = 0;
  EXPECT_EQ(burst_during_pulse_in(6, bytes), 3);
  EXPECT_GT(bytes, 63u);
  EXPECT_LT(bytes * 10.0 / 57600.0, 0.022);  // all of it inside the 23 ms echo
}

TEST(FirmwareInTheLoop, TheUartRunsAtTheRateTheFirmwareSet) {
  SimOptions o = options();
  o.max_sim_time = 0.3;
  Chip chip(o);
  std::uint32_t seq = 0;
  chip.talk([&](const StatusFrame&) { chip.host.write_all(command(++seq, 0, 0), 500); });
  const SimStats& st = chip.finish();
  EXPECT_EQ(st.ubrr, 34);
  EXPECT_TRUE(st.u2x);
  EXPECT_DOUBLE_EQ(st.chip_baud, 16e6 / (8.0 * 35.0));
  EXPECT_LT(std::abs(st.chip_baud / 57600.0 - 1.0), 0.02);
  EXPECT_GE(st.frames, 5);
  EXPECT_EQ(st.line_errors, 0);
}

TEST(FirmwareInTheLoop, LineModelSamplesEachBitInItsMiddle) {
  bool fe = true;
  for (int b = 0; b < 256; ++b) {
    EXPECT_EQ(firmware_sim::resample_byte(static_cast<std::uint8_t>(b), 57600, 57600, fe), b);
    EXPECT_FALSE(fe);
    EXPECT_EQ(firmware_sim::resample_byte(static_cast<std::uint8_t>(b), 57600, 16e6 / (8 * 35), fe), b);
    EXPECT_FALSE(fe);
  }
  // A receiver 6 % fast samples its stop bit at 9.5 / 1.06 = 8.96 sender bits: in the last data
  // bit (0 for 0x55), a framing error (the limit is 1 / 19 = 5.3 % either way).
  firmware_sim::resample_byte(0x55, 57600, 57600 * 1.06, fe);
  EXPECT_TRUE(fe);
  // The core's own setting (UBRR0 = 16, no U2X: 58823.5 baud, +2.1 %) still decodes at 8N1.
  EXPECT_EQ(firmware_sim::resample_byte(0xA5, 57600, 16e6 / (16 * 17), fe), 0xA5);
  EXPECT_FALSE(fe);
}

}  // namespace
