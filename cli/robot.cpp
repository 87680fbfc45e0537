#include "robot.hpp"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>

#include "hybridlearn/core/batch_io.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/robot/robot_plant.hpp"
#include "hybridlearn/robot/robot_system.hpp"
#include "hybridlearn/sweep/trace_csv.hpp"

namespace hybridlearn::cli {

namespace {
std::atomic<bool> g_interrupted{false};
extern "C" void on_sigint(int) { g_interrupted = true; }
}  // namespace

void add_robot_options(CLI::App& sub, RobotOptions& o) {
  sub.footer("Learner flags: every learner key of docs/sweeps.md; on the robot the defaults differ: " +
             robot::robot_learner_defaults_text() + ". Modes: value, literal.");
  sub.add_option("--port", o.port, "Serial device of the robot (e.g. /dev/ttyUSB0, or the emulator's --link)")->required();
  sub.add_option("--baud", o.baud, "Baud rate: 9600, 19200, 38400, 57600, 115200 or 230400")->capture_default_str();
  sub.add_option("--seed", o.seed, "Random seed (boundaries, the learner's choices)")->capture_default_str();
  sub.add_option("--boundaries", o.boundaries, "Decision boundaries eta")->capture_default_str();
  sub.add_option("--controllers", o.controllers, "k: 8 = the paper's set (each servo up/down/still, not both still); 16, 24, ... = random directions")
      ->capture_default_str();
  sub.add_option("--servo-min", o.servo_min, "Lowest servo angle [rad] (0 = the servo's centre)")->capture_default_str();
  sub.add_option("--servo-max", o.servo_max, "Highest servo angle [rad]")->capture_default_str();
  sub.add_option("--speed", o.speed, "Rate of a moving servo [rad/s]")->capture_default_str();
  sub.add_option("--direction", o.direction, "+1: learn to make the distance reading grow; -1: shrink")->capture_default_str();
  sub.add_option("--timeout", o.timeout, "Seconds without a status frame before a retry")->capture_default_str();
  sub.add_option("--retries", o.retries, "Retries after silent periods before giving up")->capture_default_str();
  sub.add_option("--startup-timeout", o.startup_timeout, "Seconds to wait for the first status frame (an Arduino resets when the port opens)")
      ->capture_default_str();
  sub.add_option("--max-errors", o.max_errors, "Corrupt frames, or bad readings, in a row before giving up")->capture_default_str();
  sub.add_option("--distance-range", o.distance_range, "MIN,MAX [mm]: readings outside are bad readings (HC-SR04: 20,4000); default: any")
      ->delimiter(',')->expected(2);
  sub.add_option("--state", o.state, "Save the learner's state here on error, on Ctrl-C and at the end");
  sub.add_option("--resume", o.resume, "Continue from a state saved by --state (same --seed and set-up options)");
  sub.add_option("--trace", o.trace, "Write one CSV row per boundary hit to this file");
  // The learner's keys with the robot's own defaults in their help (not train's).
  const LearnerParams robot_defaults = resolve_learner_params("value", robot::robot_learner_params, {});
  std::vector<KeySpec> keys;
  for (const LearnerKey& k : learner_keys()) {
    KeySpec spec = k.spec;
    spec.default_text = k.get ? display_text(k.get(robot_defaults)) : "value";
    keys.push_back(std::move(spec));
  }
  o.flags.add(sub, "learner", keys);
}

namespace {
// The learner keys given as flags, in the one order (mode, the robot's defaults, explicit keys).
LearnerParams robot_params(const RobotOptions& o, std::string& mode) {
  const Settings given = o.flags.given();  // errors name the flag
  try {
    std::vector<std::pair<std::string, KeyValue>> keys;
    mode = "value";
    for (const auto& [path, set] : given) {
      const std::string key = path.substr(path.find('.') + 1);
      if (key == "mode") mode = as_choice(set.value);
      else keys.emplace_back(key, set.value);
    }
    check_value(*find_key(learner_key_specs(), "mode"), KeyValue{mode});
    // The save file holds no tuning of a real robot's cycle, and tuning a noisy robot is untested.
    if (mode != "value" && mode != "literal")
      throw ValidationError("mode", "'" + mode + "' is not supported by robot (supported: value, literal)");
    return resolve_learner_params(mode, robot::robot_learner_params, keys);
  } catch (const ValidationError& e) {
    throw ValidationError(flag_for_culprit("learner." + e.culprit()), e.reason());
  }
}
}  // namespace

int run_robot(RobotOptions o) {
  std::string mode;
  const LearnerParams p = robot_params(o, mode);
  robot::RobotSetup setup;
  setup.servo_min = o.servo_min;
  setup.servo_max = o.servo_max;
  setup.speed = o.speed;
  setup.boundaries = o.boundaries;
  setup.controllers = o.controllers;
  setup.direction = o.direction;
  auto sys = std::make_shared<const robot::RobotSystem>(o.servo_min, o.servo_max, o.direction);
  LearnerBatch batch({robot::make_robot_problem(setup, o.seed, sys)}, {p}, {o.seed});
  if (!o.resume.empty()) load_batch_state(batch, o.resume, "--resume");
  robot::RobotPlantOptions po;
  if (!(o.timeout > 0 && o.startup_timeout > 0)) throw ValidationError("--timeout", "timeouts must be > 0");
  if (o.retries < 0 || o.max_errors < 0) throw ValidationError("--retries", "counts must be >= 0");
  po.timeout_ms = static_cast<int>(o.timeout * 1000);
  po.startup_timeout_ms = static_cast<int>(o.startup_timeout * 1000);
  po.retries = o.retries;
  po.max_errors = o.max_errors;
  if (o.distance_range.size() == 2) {
    if (!(o.distance_range[0] < o.distance_range[1])) throw ValidationError("--distance-range", "needs MIN < MAX");
    po.distance_min = o.distance_range[0] / 1000.0;
    po.distance_max = o.distance_range[1] / 1000.0;
  }
  po.interrupted = &g_interrupted;
  std::unique_ptr<CsvTrace> trace;
  if (!o.trace.empty()) trace = std::make_unique<CsvTrace>(o.trace, 0);
  robot::LineChannel port = robot::open_serial(o.port, o.baud);
  robot::RobotPlant plant(port, po);

  std::printf("hybridlearn robot: port=%s baud=%d eta=%d k=%d seed=%llu mode=%s reward=%s direction=%+d%s%s\n",
              o.port.c_str(), o.baud, o.boundaries, o.controllers, static_cast<unsigned long long>(o.seed), mode.c_str(),
              std::string(to_string(p.reward)).c_str(), o.direction, o.resume.empty() ? "" : " resumed from ", o.resume.c_str());
  std::fflush(stdout);
  auto save = [&] {
    if (o.state.empty()) return;
    save_batch_state(batch, o.state, "--state");
    std::fprintf(stderr, "hybridlearn robot: learner state saved to %s (continue with --resume %s)\n", o.state.c_str(),
                 o.state.c_str());
  };
  auto link_summary = [&] {
    const robot::LinkStats& s = plant.stats();
    std::printf("link: %ld status frames, %ld corrupt, %ld lost, %ld stale, %ld bad readings, %ld timeouts (retries), "
                "%ld commands\n",
                s.frames, s.corrupt, s.lost, s.stale, s.bad_readings, s.timeouts, s.commands);
  };
  struct sigaction sa {}, old {};
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, &old);
  Learner learner(trace.get());
  try {
    plant.anchor(batch);
    if (o.resume.empty()) {
      std::vector<double> g(static_cast<std::size_t>(o.boundaries));
      const double x[2] = {batch.x[batch.at(0, 0)], batch.x[batch.at(1, 0)]};
      lane_guards(batch, 0, x, 1, g.data());
      if (const int i = first_face_outside(g.data(), o.boundaries); i >= 0)
        throw ValidationError("robot", "the servos start at (" + std::to_string(x[0]) + ", " + std::to_string(x[1]) +
                                             ") rad, outside boundary " + std::to_string(i + 1) +
                                             ": move them to the middle of their range (0, 0)");
      learner.start(batch);
    }
    plant.run(batch, learner);
  } catch (const robot::LinkError& e) {
    ::sigaction(SIGINT, &old, nullptr);
    plant.stop();
    std::fprintf(stderr, "hybridlearn: error: %s (after %lld learning hits)\n", e.what(), static_cast<long long>(batch.hits[0]));
    link_summary();
    save();
    return 3;
  }
  ::sigaction(SIGINT, &old, nullptr);
  if (trace) trace->close();
  save();
  const LaneResult& r = batch.results[0];
  link_summary();
  if (r.failed()) {
    std::printf("FAILED after %ld learning hits: %s\n", r.learning_hits, r.failure.c_str());
    return 1;
  }
  if (r.periodic) std::printf("learning: converged after %ld iterations; ", r.periodic_iterations);
  else std::printf("learning: not converged within %ld hits; ", p.max_hits);
  std::printf("%ld learning hits (%ld explorations), robot time %.2f s\n", r.learning_hits, r.explore_hits, r.sim_time);
  std::printf("greedy rate %.4f m/s over %ld evaluation hits\n", r.greedy_rate, p.eval_hits);
  return 0;
}

}  // namespace hybridlearn::cli
