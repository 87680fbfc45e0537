#include "robot_emulator.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <unistd.h>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn::cli {

void add_robot_emulator_options(CLI::App& sub, RobotEmulatorOptions& o) {
  robot::EmulatorOptions& e = o.emu;
  sub.add_option("--link", o.link, "Also make this path a symlink to the pty (removed on exit)");
  sub.add_option("--plant", o.plant, "Simulated robot: brockett (stand-in: n_I = 2 angles, x_E = swept area as the distance) "
                                     "or scooter (the Section IV-D robot of docs/systems.md, distance = its x [m], "
                                     "servo positions from the middle of each servo's range)")
      ->capture_default_str();
  sub.add_option("--dt", e.dt, "Seconds of robot time per status frame")->capture_default_str();
  sub.add_option("--substeps", e.substeps, "RK4 steps per frame")->capture_default_str();
  sub.add_option("--time-scale", e.time_scale, "0: lockstep (each frame waits for the host's reply, faster than real time); "
                                               "> 0: real time x this")->capture_default_str();
  sub.add_option("--servo-limit", e.servo_limit, "The servos stop at +- this [rad] (the firmware's limit; host: --servo-min/max)")
      ->capture_default_str();
  sub.add_option("--distance-origin", e.distance_origin, "Metres added to the reported distance")->capture_default_str();
  sub.add_option("--connect-timeout", o.connect_timeout, "Seconds to wait for the host before giving up")->capture_default_str();
  sub.add_option("--corrupt-every", e.corrupt_every, "Fault: every N-th frame has a wrong checksum")->capture_default_str();
  sub.add_option("--bad-reading-every", e.bad_reading_every, "Fault: every N-th frame reports no echo")->capture_default_str();
  sub.add_option("--bad-reading-after", e.bad_reading_after, "Fault: every frame after the N-th reports no echo")->capture_default_str();
  sub.add_option("--go-silent-after", e.go_silent_after, "Fault: send nothing after N frames")->capture_default_str();
  sub.add_option("--hang-up-after", e.hang_up_after, "Fault: close the port after N frames")->capture_default_str();
  sub.add_option("--max-frames", e.max_frames, "Stop after N frames (0: when the host disconnects)")->capture_default_str();
}

int run_robot_emulator(const RobotEmulatorOptions& o) {
  if (!(o.connect_timeout > 0)) throw ValidationError("--connect-timeout", "must be > 0");
  robot::EmulatorOptions e = o.emu;
  e.connect_timeout_ms = static_cast<int>(o.connect_timeout * 1000);
  const robot::EmulatedPlant plant = robot::make_emulated_plant(o.plant);
  e.servo_zero = plant.servo_zero;
  robot::RobotEmulator emu(plant.system, plant.x0, e);
  robot::Pty pty = robot::open_pty();
  if (!o.link.empty()) {
    ::unlink(o.link.c_str());  // a stale link from an earlier run
    if (::symlink(pty.slave_path.c_str(), o.link.c_str()) != 0)
      throw ValidationError("--link", "cannot create '" + o.link + "': " + std::strerror(errno));
  }
  std::printf("robot-emulator: %s on %s%s%s (%s, dt %g s)\n", o.plant.c_str(), pty.slave_path.c_str(),
              o.link.empty() ? "" : " = ", o.link.c_str(), e.time_scale == 0 ? "lockstep" : "real time", e.dt);
  std::fflush(stdout);
  const robot::EmulatorStats st = emu.serve(pty.master);
  if (!o.link.empty()) ::unlink(o.link.c_str());
  std::printf("robot-emulator: %s; %ld frames, %ld commands (%ld bad), %ld frames without a reply, robot time %.2f s\n",
              st.end.c_str(), st.frames, st.commands, st.bad_commands, st.missed_replies, st.sim_time);
  return st.end == "no host connected" ? 1 : 0;
}

}  // namespace hybridlearn::cli
