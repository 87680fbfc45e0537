#pragma once
// `hybridlearn robot`: runs the learner on a real two-servo robot (paper Section IV-D) over a
// serial link (docs/robot-protocol.md), saving the learner's state on error and at the end.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/core/learner_params.hpp"
#include "schema_flags.hpp"

namespace hybridlearn::cli {

struct RobotOptions {
  std::string port;
  int baud = 57600;
  std::uint64_t seed = 1;
  int boundaries = 4;
  int controllers = 8;
  double servo_min = -0.8, servo_max = 0.8, speed = 1.0;
  int direction = 1;
  double timeout = 0.5, startup_timeout = 3.0;
  int retries = 3, max_errors = 10;
  std::vector<double> distance_range;  // mm, MIN,MAX
  std::string state, resume, trace;
  SchemaFlags flags;  // the learner keys
};

void add_robot_options(CLI::App& sub, RobotOptions& o);
// Exit status: 0 done, 1 the learner failed (e.g. no crossing in --max-segment), 3 the link
// failed (the state so far is saved when --state is given); ValidationError for bad input.
int run_robot(RobotOptions o);

}  // namespace hybridlearn::cli
