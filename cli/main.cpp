// hybridlearn: the command-line front end. Each subcommand parses its flags (CLI11), builds the
// learners' problems, runs them, and prints a summary. Errors in the input exit with status 2 and
// a message naming the flag or value at fault.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/trainer.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"
#include "hybridlearn/systems/brockett.hpp"
#include "hybridlearn/systems/serpent.hpp"
#include "mpi_sweep.hpp"
#include "robot.hpp"
#include "robot_emulator.hpp"
#include "hybridlearn/systems/scooter.hpp"
#include "simulate.hpp"
#include "sweep.hpp"
#include "hybridlearn/core/trace_csv.hpp"

namespace hl = hybridlearn;

namespace {

struct TrainOptions {
  std::string system = "brockett";
  int boundaries = 4;
  int controllers = 0;  // 0: the system's default (32 for Brockett, 21 N for the serpent)
  int links = 15;
  std::string drag = "componentwise";
  std::string direction = "forward";  // scooter: reward +xdot or -xdot
  std::uint64_t seed = 1;
  int trials = 1;
  std::string mode = "value";
  std::string integrator;  // "": analytic for Brockett, dopri for the serpent
  std::string trace;
  std::string exploration, boundary_step, reward;
  double rtol = 0, atol = 0;  // 0: the integrator's default
  int threads = 0;
  int batch = 8;
  long max_hits = 0;  // 0: the system's default
  bool corner_eps_given = false;
  bool list_trials = false;  // print every trial's line, not only up to 20
  bool sigma_given = false;  // --sigma-th2 / --sigma-inf2 given (the scooter rescales the defaults)
  bool c_given = false;      // --c given (likewise)
  hl::LearnerParams params;
};

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}
double std_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

hl::IntegratorFactory make_factory(const std::string& name, double rtol, double atol) {
  if (rtol < 0 || !std::isfinite(rtol)) throw hl::ValidationError("--rtol", "must be finite and > 0");
  if (atol < 0 || !std::isfinite(atol)) throw hl::ValidationError("--atol", "must be finite and > 0");
  if (name == "analytic") return [] { return std::make_unique<hl::AnalyticIntegrator>(); };
  if (name == "cvode") {
    hl::CvodeOptions co;
    if (rtol > 0) co.rtol = rtol;
    if (atol > 0) co.atol = atol;
    return [co] { return std::make_unique<hl::CvodeIntegrator>(co); };
  }
  if (name == "dopri") {
    hl::DopriOptions d;
    if (rtol > 0) d.rtol = rtol;
    if (atol > 0) d.atol = atol;
    return [d] { return std::make_unique<hl::BatchedDopriIntegrator>(d); };
  }
  throw hl::ValidationError("--integrator", "unknown integrator '" + name + "' (expected analytic, cvode or dopri)");
}

int run_train(TrainOptions o) {
  if (o.trials < 1) throw hl::ValidationError("--trials", "must be at least 1");
  if (o.max_hits < 0) throw hl::ValidationError("--max-hits", "must be >= 1 (or 0 for the system's default)");
  const bool serpent = o.system == "serpent", scooter = o.system == "scooter";
  if (!serpent && !scooter && o.system != "brockett")
    throw hl::ValidationError("--system", "unknown system '" + o.system + "' (available: brockett, serpent, scooter)");
  hl::LearnerParams p = hl::apply_mode(o.params, o.mode);
  if (serpent) {  // the serpent's defaults, except a corner distance that was given
    const double given = p.corner_eps;
    p = hl::serpent_learner_params(p);
    if (o.corner_eps_given) p.corner_eps = given;
  }
  if (scooter) {  // the scooter reads the learner's constants in cm/s, except those given
    const hl::LearnerParams given = p;
    p = hl::scooter_learner_params(p);
    if (o.sigma_given) p.sigma_th2 = given.sigma_th2, p.sigma_inf2 = given.sigma_inf2;
    if (o.c_given) p.c = given.c;
  }
  if (o.max_hits > 0) p.max_hits = o.max_hits;
  if (!o.exploration.empty()) p.exploration = hl::parse_exploration(o.exploration);
  if (!o.boundary_step.empty()) p.step = hl::parse_boundary_step(o.boundary_step);
  if (!o.reward.empty()) p.reward = hl::parse_reward(o.reward);
  hl::validate_params(p);
  if (o.integrator.empty()) o.integrator = serpent || scooter ? "dopri" : "analytic";

  std::function<hl::LearningProblem(std::uint64_t)> make;
  std::vector<hl::ReferenceRate> refs;
  std::string shape;
  if (serpent) {
    auto sys = std::make_shared<const hl::SerpentSystem>(o.links, hl::parse_serpent_drag(o.drag));
    hl::SerpentSetup setup;
    setup.links = o.links;
    setup.controllers = o.controllers ? o.controllers : 21 * o.links;
    make = [setup, sys](std::uint64_t s) { return hl::make_serpent_problem(setup, s, sys); };
    shape = "links=" + std::to_string(o.links) + " eta=" + std::to_string(2 * o.links) +
            " k=" + std::to_string(setup.controllers) + " drag=" + o.drag;
  } else if (scooter) {
    if (o.direction != "forward" && o.direction != "backward")
      throw hl::ValidationError("--direction", "must be forward or backward, got '" + o.direction + "'");
    hl::ScooterSetup setup;
    setup.boundaries = o.boundaries;
    setup.direction = o.direction == "forward" ? 1 : -1;
    auto sys = std::make_shared<const hl::ScooterSystem>(hl::ScooterParams{}, setup.direction);
    make = [setup, sys](std::uint64_t s) { return hl::make_scooter_problem(setup, s, sys); };
    refs = sys->references();
    shape = "direction=" + o.direction + " eta=" + std::to_string(o.boundaries) + " k=8";
  } else {
    auto sys = std::make_shared<const hl::BrockettSystem>();
    hl::BrockettSetup setup;
    setup.boundaries = o.boundaries;
    setup.controllers = o.controllers ? o.controllers : 32;
    make = [setup, sys](std::uint64_t s) { return hl::make_brockett_problem(setup, s, sys); };
    refs = sys->references();
    shape = "eta=" + std::to_string(o.boundaries) + " k=" + std::to_string(setup.controllers);
  }
  // One trial: the seed itself; more: seeds derived from (seed, trial index).
  auto seed_of = [&o](int i) {
    return o.trials == 1 ? o.seed : hl::derive_seed(o.seed, static_cast<std::uint64_t>(i));
  };
  make(seed_of(0));  // fail fast, on this thread, on a bad set-up
  hl::LearnerSource src;
  src.count = o.trials;
  src.problem = [&](int i) { return make(seed_of(i)); };
  src.params = [p](int) { return p; };
  src.seed = seed_of;
  hl::ParallelOptions po;
  po.threads = o.threads;
  po.chunk_lanes = o.batch;
  const hl::IntegratorFactory factory = make_factory(o.integrator, o.rtol, o.atol);
  std::unique_ptr<hl::CsvTrace> trace;
  if (!o.trace.empty()) trace = std::make_unique<hl::CsvTrace>(o.trace, 0);

  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<hl::LaneResult> results = hl::train_parallel(src, factory, po, trace.get());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (trace) trace->close();

  std::printf("hybridlearn train: system=%s %s mode=%s (exploration=%s, boundary-step=%s, reward=%s) "
              "integrator=%s seed=%llu trials=%d\n",
              o.system.c_str(), shape.c_str(), o.mode.c_str(), std::string(hl::to_string(p.exploration)).c_str(),
              std::string(hl::to_string(p.step)).c_str(), std::string(hl::to_string(p.reward)).c_str(),
              o.integrator.c_str(), static_cast<unsigned long long>(o.seed), o.trials);
  std::vector<double> iters, rates, pct, pct_bound;
  int failed = 0, not_conv = 0;
  long hits = 0, steps = 0, rhs = 0;
  for (int i = 0; i < o.trials; ++i) {
    const hl::LaneResult& r = results[static_cast<std::size_t>(i)];
    hits += r.learning_hits;
    steps += r.integrator_steps;
    rhs += r.rhs_evals;
    if (r.failed) {
      ++failed;
      std::printf("trial %d (seed %llu): FAILED: %s\n", i + 1, static_cast<unsigned long long>(r.seed), r.failure.c_str());
      continue;
    }
    if (r.converged) iters.push_back(static_cast<double>(r.iterations));
    else ++not_conv;
    rates.push_back(r.greedy_rate);
    std::string line = r.converged ? "converged after " + std::to_string(r.iterations) + " iterations"
                                   : "not converged within " + std::to_string(p.max_hits) + " hits";
    char buf[256];
    std::snprintf(buf, sizeof buf, "; greedy rate %.4f", r.greedy_rate);
    line += buf;
    if (r.tune_start >= 0) {
      std::snprintf(buf, sizeof buf, " (cycle tuned from hit %ld: %ld of %ld moves kept, last measured %.4f)", r.tune_start,
                    r.tune_accepted, r.tune_trials, r.tune_rate);
      line += buf;
    }
    if (scooter) {  // rates are in m/s; speeds read better in cm/s
      std::snprintf(buf, sizeof buf, " m/s = %.3f cm/s, %.1f %% of the %s %.3f cm/s", 100.0 * r.greedy_rate,
                    100.0 * r.greedy_rate / refs[0].rate, refs[0].name.c_str(), 100.0 * refs[0].rate);
      line += buf;
      pct.push_back(100.0 * r.greedy_rate / refs[0].rate);
    }
    if (refs.size() >= 2) {
      pct.push_back(100.0 * r.greedy_rate / refs[0].rate);
      pct_bound.push_back(100.0 * r.greedy_rate / refs[1].rate);
      std::snprintf(buf, sizeof buf, " = %.1f %% of the %s, %.1f %% of the %s %.4f", pct.back(), refs[0].name.c_str(),
                    pct_bound.back(), refs[1].name.c_str(), refs[1].rate);
      line += buf;
    }
    if (o.trials <= 20 || o.list_trials) std::printf("trial %d (seed %llu): %s\n", i + 1, static_cast<unsigned long long>(r.seed), line.c_str());
  }
  if (o.trials > 1) {
    std::printf("summary: %d trials, %zu converged (mean %.0f iterations), %d not converged, %d failed; "
                "greedy rate %.4f +- %.4f",
                o.trials, iters.size(), mean_of(iters), not_conv, failed, mean_of(rates), std_of(rates));
    if (scooter)
      std::printf(" m/s = %.3f +- %.3f cm/s; %% of the %s %.1f +- %.1f", 100.0 * mean_of(rates), 100.0 * std_of(rates),
                  refs[0].name.c_str(), mean_of(pct), std_of(pct));
    else if (!pct.empty())
      std::printf("; %% of sinusoid %.1f +- %.1f; %% of bound %.1f +- %.1f", mean_of(pct), std_of(pct),
                  mean_of(pct_bound), std_of(pct_bound));
    std::printf("\n");
  }
  std::printf("wall time %.3f s (%ld learning updates, %.3g updates/s; %.1f integrator steps and %.1f right-hand "
              "sides per update, evaluation included)\n",
              wall, hits, hits / wall, static_cast<double>(steps) / std::max(1L, hits),
              static_cast<double>(rhs) / std::max(1L, hits));
  return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hybridlearn: learn switching policies and decision boundaries of hybrid robots\n"
               "(O'Flaherty & Egerstedt, \"Low-Dimensional Learning for Complex Robots\")"};
  app.require_subcommand(1);
  TrainOptions o;
  auto* train = app.add_subcommand("train", "Learn a system with Algorithm 1 and report the greedy policy's rate");
  train->add_option("--system", o.system, "System to learn: brockett, serpent or scooter")
      ->check(CLI::IsMember({"brockett", "serpent", "scooter"}))->capture_default_str();
  train->add_option("--direction", o.direction, "Scooter: forward (reward +xdot) or backward (-xdot); rates print in m/s and cm/s")
      ->check(CLI::IsMember({"forward", "backward"}))->capture_default_str();
  train->add_option("--boundaries", o.boundaries, "Brockett and scooter: number of decision boundaries eta")->capture_default_str();
  train->add_option("--controllers", o.controllers, "Number of primitive controllers k (default 32 for Brockett, 21 N for the serpent)");
  train->add_option("--links", o.links, "Serpent: number of links N (eta = 2N)")->capture_default_str();
  train->add_option("--drag", o.drag, "Serpent drag reading: componentwise, isotropic, prose or literal (docs/systems.md)")
      ->capture_default_str();
  train->add_option("--seed", o.seed, "Random seed (controllers, boundaries and the learner's choices)")->capture_default_str();
  train->add_option("--trials", o.trials, "Learners to run; with more than one, learner i uses a seed derived from (seed, i)")->capture_default_str();
  train->add_option("--threads", o.threads, "Worker threads (0: all)")->capture_default_str();
  train->add_option("--batch", o.batch, "Learners per structure-of-arrays batch")->capture_default_str();
  train->add_option("--mode", o.mode, "Reading of the paper: value (default) or literal; beyond it: oriented or adaptive (see docs/algorithm.md)")
      ->check(CLI::IsMember({"value", "literal", "oriented", "adaptive"}))->capture_default_str();
  train->add_option("--integrator", o.integrator,
                    "analytic (exact segments, Brockett), dopri (batched Dormand-Prince), cvode (SUNDIALS); "
                    "default analytic for Brockett, dopri for the serpent");
  train->add_flag("--list-trials", o.list_trials, "Print every trial's line (by default only up to 20 trials)");
  train->add_option("--trace", o.trace, "Write one CSV row per boundary hit of the first learner to this file");
  train->add_option("--exploration", o.exploration, "Override the mode's exploration rule: value or per-pair");
  train->add_option("--boundary-step", o.boundary_step, "Override the mode's boundary step: local, literal or frozen");
  train->add_option("--reward", o.reward, "Segment reward: mean (Brockett default), integral (serpent default) or excess (integral - average rate x duration)");
  train->add_option("--alpha", o.params.alpha, "Learning rate alpha of (10)")->capture_default_str();
  train->add_option("--alpha-decay", o.params.alpha_decay,
                    "Pair visits tau: the n-th update of a pair uses alpha / (1 + n / tau) (0: constant alpha)")
      ->capture_default_str();
  train->add_option("--gamma", o.params.gamma, "Discount gamma of (10)")->capture_default_str();
  train->add_option("--c", o.params.c, "Boundary step size c (scooter default: 1e2 x this, rates in m/s)")
      ->capture_default_str()->each([&o](const std::string&) { o.c_given = true; });
  train->add_option("--delta-p", o.params.delta_p, "Boundary probe size |dp|")->capture_default_str();
  train->add_option("--sigma-n2", o.params.sigma_n2, "Variance window sigma_n^2 (updates)")->capture_default_str();
  train->add_option("--sigma-th2", o.params.sigma_th2, "Exploitation threshold sigma_th^2 (scooter default: 1e-4 x this, rates in m/s)")
      ->capture_default_str()->each([&o](const std::string&) { o.sigma_given = true; });
  train->add_option("--sigma-inf2", o.params.sigma_inf2, "Variance of under-visited pairs sigma_inf^2 (scooter default: 1e-4 x this)")
      ->capture_default_str()->each([&o](const std::string&) { o.sigma_given = true; });
  train->add_option("--max-hits", o.max_hits, "Learning hits before giving up (default 40000 Brockett, 200000 serpent)");
  train->add_option("--post-hits", o.params.post_convergence_hits, "Learning hits after convergence")->capture_default_str();
  train->add_option("--converge-window", o.params.converge_window, "Exploiting hits that make a limit cycle")->capture_default_str();
  train->add_option("--eval-hits", o.params.eval_hits, "Hits the greedy rate is measured over")->capture_default_str();
  train->add_option("--corner-eps", o.params.corner_eps, "Corner rule distance, as a fraction of the box width (default 1e-4 Brockett, 0.1 serpent)")
      ->each([&o](const std::string&) { o.corner_eps_given = true; });
  train->add_option("--rtol", o.rtol, "Integrator relative tolerance (default 1e-8 cvode, 1e-6 dopri)");
  train->add_option("--atol", o.atol, "Integrator absolute tolerance (default 1e-10 cvode, 1e-9 dopri)");

  hl::cli::SimulateOptions so;
  auto* sim = app.add_subcommand("simulate", "Replay a controller sequence on a system and print the state at each boundary hit");
  hl::cli::add_simulate_options(*sim, so);
  hl::cli::SweepCliOptions swo;
  auto* sweep = app.add_subcommand("sweep", "Run a TOML-defined sweep of learners into a results directory (docs/sweeps.md)");
  hl::cli::add_sweep_options(*sweep, swo);
  hl::cli::MergeCliOptions mo;
  auto* merge = app.add_subcommand("merge", "Join the shard directories of one sweep into one results.csv");
  hl::cli::add_merge_options(*merge, mo);
  for (int i = 0; i < argc; ++i) swo.command_line += (i ? " " : "") + std::string(argv[i]);
  hl::cli::RobotOptions ro;
  auto* robot = app.add_subcommand("robot", "Learn on a real two-servo robot over a serial link (docs/robot-protocol.md)");
  hl::cli::add_robot_options(*robot, ro);
  hl::cli::RobotEmulatorOptions eo;
  auto* emu = app.add_subcommand("robot-emulator", "Simulate the robot on a pseudo-terminal for `hybridlearn robot --port`");
  hl::cli::add_robot_emulator_options(*emu, eo);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (*train) return run_train(o);
    if (*sim) return hl::cli::run_simulate(so);
    if (*sweep) return hl::cli::run_sweep_command(swo);
    if (*merge) return hl::cli::run_merge_command(mo);
    if (*robot) return hl::cli::run_robot(ro);
    if (*emu) return hl::cli::run_robot_emulator(eo);
  } catch (const hl::Error& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
