// hybridlearn-firmware-sim: the scooter's firmware on a simulated ATmega328P (simavr), its UART on
// a pseudo-terminal for `hybridlearn robot --port PTY --baud 57600`, its servos and sensor wired
// to the simulated scooter (firmware_sim/avr_loop.hpp, docs/robot-protocol.md).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>

#include <CLI/CLI.hpp>

#include "avr_loop.hpp"
#include "hybridlearn/base/error.hpp"

namespace fs = hybridlearn::firmware_sim;
namespace robot = hybridlearn::robot;

namespace {
void add_options(CLI::App& app, fs::SimOptions& o, std::string& link) {
  app.add_option("--elf", o.elf, "The firmware (scripts/build-firmware's scooter.elf)")->capture_default_str();
  app.add_option("--link", link, "Also make this path a symlink to the pty (removed on exit)");
  app.add_option("--plant", o.plant, "The simulated robot (robot-emulator's --plant)")->capture_default_str();
  app.add_option("--distance-origin", o.distance_origin, "Metres from the sensor to the wall at the start")->capture_default_str();
  app.add_option("--servo-speed", o.servo_speed, "rad/s: the fastest a servo follows its pulse")->capture_default_str();
  app.add_option("--us-centre", o.us_centre, "The servos' pulse width at their centre [us]")->capture_default_str();
  app.add_option("--us-per-rad", o.us_per_rad, "The servos' pulse width per radian [us]")->capture_default_str();
  app.add_option("--host-baud", o.host_baud, "The host UART's real baud rate (the line model)")->capture_default_str();
  app.add_option("--reply-delay", o.reply_delay_ms, "ms of simulated time from a status frame to the host's reply")
      ->capture_default_str();
  app.add_option("--lockstep-timeout", o.lockstep_timeout_ms,
                 "ms (wall) to wait for the host's reply to each status frame; 0: no lockstep")->capture_default_str();
  app.add_flag("--reply-at-trigger", o.reply_at_trigger, "Hold the host's bytes until the next sensor trigger (pulseIn)");
  app.add_option("--corrupt-every", o.corrupt_every, "Fault: flip a bit in every N-th frame, each direction")->capture_default_str();
  app.add_option("--no-echo-after", o.no_echo_after, "Fault: the sensor hears no echo after N status frames")->capture_default_str();
  app.add_option("--max-sim-time", o.max_sim_time, "Stop after this many simulated seconds (0: when the host leaves)")
      ->capture_default_str();
  app.add_option("--connect-timeout", o.connect_timeout_ms, "ms to wait for a host")->capture_default_str();
}

void print_stats(const fs::FirmwareSim& sim, const fs::SimStats& st, double host_baud) {
  std::printf("firmware-sim: %s; %ld status frames (%ld corrupted on purpose), %ld commands (%ld corrupted on purpose), "
              "%ld line errors, %ld flow stalls\n", st.end.c_str(), st.frames, st.frames_corrupted, st.commands,
              st.commands_corrupted, st.line_errors, st.flow_stalls);
  std::printf("firmware-sim: UART UBRR0 %d U2X0 %d: %.1f baud (%+.2f %% against the host's %.0f)\n", st.ubrr, st.u2x ? 1 : 0,
              st.chip_baud, st.chip_baud > 0 ? 100.0 * (st.chip_baud / host_baud - 1.0) : 0.0, host_baud);
  std::printf("firmware-sim: servo pulses %ld, %ld (%.2f Hz), %zu width changes, %ld, %ld pin edges off OCR1x by > 1 us\n",
              st.pulse_count[0], st.pulse_count[1], st.sim_time > 0 ? st.pulse_count[0] / st.sim_time : 0.0, st.pulses.size(),
              st.pulse_pin_mismatch[0], st.pulse_pin_mismatch[1]);
  // A command's seq is unique (the host counts up), so a corrupted one the firmware applied would
  // show up as the cmd of a status frame.
  std::set<long> reported;
  for (const fs::StatusSeen& s : st.status)
    if (s.decoded) reported.insert(s.cmd);
  long applied_intact = 0, applied_corrupt = 0;
  for (const fs::CommandDelivery& d : st.deliveries) {
    if (d.seq < 0 || !reported.count(d.seq)) continue;
    ++(d.corrupted ? applied_corrupt : applied_intact);
  }
  std::printf("firmware-sim: commands applied by the firmware (seen as a status frame's cmd): %ld intact, %ld corrupted\n",
              applied_intact, applied_corrupt);
  // The HC-SR04 as the firmware measured it (pulseIn at 16 MHz) against the plant's distance.
  double sum_err = 0.0, max_err = 0.0, sum_lag = 0.0;
  long echoes = 0, lags = 0;
  for (const fs::StatusSeen& s : st.status) {
    if (!s.decoded || s.t_trigger <= 0.0) continue;
    sum_lag += s.t_sent - s.t_trigger;
    ++lags;
    if (s.true_mm <= 0.0 || (s.flags & 1)) continue;
    const double e = (static_cast<double>(s.dist_mm) - s.true_mm) / s.true_mm;
    sum_err += e;
    max_err = std::max(max_err, std::abs(e));
    ++echoes;
  }
  if (echoes)
    std::printf("firmware-sim: %ld distance readings: mean error %+.2f %%, largest %.2f %% (pulseIn against the plant)\n", echoes,
                100.0 * sum_err / echoes, 100.0 * max_err);
  if (lags) std::printf("firmware-sim: status frame's last byte %.2f ms after the trigger (mean)\n", 1e3 * sum_lag / lags);
  std::printf("firmware-sim: simulated %.2f s in %.2f s wall (%.1f x real time), %.1f status frames/s wall; distance %.4f m\n",
              st.sim_time, st.wall_time, st.wall_time > 0 ? st.sim_time / st.wall_time : 0.0,
              st.wall_time > 0 ? st.frames / st.wall_time : 0.0, st.final_distance);
  std::printf("firmware-sim: best hand gait forward %.5f m/s, backward %.5f m/s\n", sim.hand_gait_rate(+1),
              sim.hand_gait_rate(-1));
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The scooter's firmware on a simulated ATmega328P, its UART on a pty"};
  fs::SimOptions o;
#ifdef HYBRIDLEARN_FIRMWARE_ELF
  o.elf = HYBRIDLEARN_FIRMWARE_ELF;
#endif
  std::string link;
  add_options(app, o, link);
  CLI11_PARSE(app, argc, argv);
  try {
    fs::FirmwareSim sim(o);
    robot::Pty pty = robot::open_pty();
    if (!link.empty()) {
      ::unlink(link.c_str());  // a stale link from an earlier run
      if (::symlink(pty.slave_path.c_str(), link.c_str()) != 0)
        throw hybridlearn::ValidationError("--link", "cannot create '" + link + "': " + std::strerror(errno));
    }
    std::printf("firmware-sim: %s on %s%s%s (%s)\n", o.elf.c_str(), pty.slave_path.c_str(), link.empty() ? "" : " = ",
                link.c_str(), o.lockstep_timeout_ms > 0 ? "lockstep" : "free-running");
    std::fflush(stdout);
    const fs::SimStats st = sim.serve(pty.master);
    if (!link.empty()) ::unlink(link.c_str());
    print_stats(sim, st, o.host_baud);
    return st.end == "no host connected" || st.end.rfind("the firmware stopped", 0) == 0 ? 1 : 0;
  } catch (const std::exception& e) {  // bad input (ValidationError names the culprit), or simavr failed
    std::fprintf(stderr, "hybridlearn-firmware-sim: error: %s\n", e.what());
    return 2;
  }
}
