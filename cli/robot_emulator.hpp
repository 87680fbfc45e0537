#pragma once
// `hybridlearn robot-emulator`: a simulated robot speaking docs/robot-protocol.md on a
// pseudo-terminal, so `hybridlearn robot --port <its pty>` runs without hardware.
#include <string>

#include <CLI/CLI.hpp>

#include "hybridlearn/robot/emulator.hpp"

namespace hybridlearn::cli {

struct RobotEmulatorOptions {
  std::string link;              // symlink to the pty slave (for scripts)
  std::string plant = "brockett";
  double connect_timeout = 30.0;  // s
  robot::EmulatorOptions emu;
};

void add_robot_emulator_options(CLI::App& sub, RobotEmulatorOptions& o);
int run_robot_emulator(const RobotEmulatorOptions& o);

}  // namespace hybridlearn::cli
