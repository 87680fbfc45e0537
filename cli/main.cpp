// hybridlearn: the command-line front end. Each subcommand parses its flags (CLI11), builds the
// learners' problems, runs them on a batch, and prints a summary.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/core/rng.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/systems/brockett.hpp"
#include "trace_csv.hpp"

namespace hl = hybridlearn;

namespace {

struct TrainOptions {
  std::string system = "brockett";
  int boundaries = 4;
  int controllers = 32;
  std::uint64_t seed = 1;
  int trials = 1;
  std::string mode = "value";
  std::string integrator = "analytic";
  std::string trace;
  std::string exploration, boundary_step, reward;
  double rtol = 1e-8, atol = 1e-10;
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

int run_train(const TrainOptions& o) {
  if (o.system != "brockett")
    throw hl::ValidationError("--system", "unknown system '" + o.system + "' (available: brockett)");
  if (o.trials < 1) throw hl::ValidationError("--trials", "must be at least 1");
  hl::LearnerParams p = hl::apply_mode(o.params, o.mode);
  if (!o.exploration.empty()) p.exploration = hl::parse_exploration(o.exploration);
  if (!o.boundary_step.empty()) p.step = hl::parse_boundary_step(o.boundary_step);
  if (!o.reward.empty()) p.reward = hl::parse_reward(o.reward);
  hl::validate_params(p);

  auto sys = std::make_shared<const hl::BrockettSystem>();
  hl::BrockettSetup setup;
  setup.boundaries = o.boundaries;
  setup.controllers = o.controllers;
  std::vector<hl::LearningProblem> problems;
  std::vector<hl::LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < o.trials; ++i) {
    // One trial: the seed itself; more: seeds derived from (seed, trial index).
    const std::uint64_t s = o.trials == 1 ? o.seed : hl::derive_seed(o.seed, static_cast<std::uint64_t>(i));
    problems.push_back(hl::make_brockett_problem(setup, s, sys));
    params.push_back(p);
    seeds.push_back(s);
  }
  hl::LearnerBatch batch(problems, params, seeds);

  std::unique_ptr<hl::SegmentIntegrator> integ;
  if (o.integrator == "analytic") {
    integ = std::make_unique<hl::AnalyticIntegrator>();
  } else if (o.integrator == "cvode") {
    hl::CvodeOptions co;
    co.rtol = o.rtol;
    co.atol = o.atol;
    if (!(co.rtol > 0 && std::isfinite(co.rtol))) throw hl::ValidationError("--rtol", "must be finite and > 0");
    if (!(co.atol > 0 && std::isfinite(co.atol))) throw hl::ValidationError("--atol", "must be finite and > 0");
    integ = std::make_unique<hl::CvodeIntegrator>(co);
  } else {
    throw hl::ValidationError("--integrator", "unknown integrator '" + o.integrator + "' (expected analytic or cvode)");
  }
  std::unique_ptr<hl::cli::CsvTrace> trace;
  if (!o.trace.empty()) trace = std::make_unique<hl::cli::CsvTrace>(o.trace, 0);

  const auto t0 = std::chrono::steady_clock::now();
  hl::train(batch, *integ, trace.get());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (trace) trace->close();

  const auto refs = sys->references();
  std::printf("hybridlearn train: system=brockett eta=%d k=%d mode=%s (exploration=%s, boundary-step=%s, reward=%s) "
              "integrator=%s seed=%llu trials=%d\n",
              o.boundaries, o.controllers, o.mode.c_str(), std::string(hl::to_string(p.exploration)).c_str(),
              std::string(hl::to_string(p.step)).c_str(), std::string(hl::to_string(p.reward)).c_str(),
              o.integrator.c_str(), static_cast<unsigned long long>(o.seed), o.trials);
  std::vector<double> iters, pct, pct_bound;
  int failed = 0, not_conv = 0;
  for (int i = 0; i < batch.lanes(); ++i) {
    const hl::LaneResult& r = batch.results[static_cast<std::size_t>(i)];
    if (r.failed) {
      ++failed;
      std::printf("trial %d (seed %llu): FAILED: %s\n", i + 1, static_cast<unsigned long long>(r.seed), r.failure.c_str());
      continue;
    }
    if (r.converged) iters.push_back(static_cast<double>(r.iterations));
    else ++not_conv;
    pct.push_back(100.0 * r.greedy_rate / refs[0].rate);
    pct_bound.push_back(100.0 * r.greedy_rate / refs[1].rate);
    if (o.trials == 1 || o.trials <= 20) {
      std::printf("trial %d (seed %llu): %s", i + 1, static_cast<unsigned long long>(r.seed),
                  r.converged ? ("converged after " + std::to_string(r.iterations) + " iterations").c_str()
                              : ("not converged within " + std::to_string(p.max_hits) + " hits").c_str());
      std::printf("; greedy rate %.4f = %.1f %% of the %s, %.1f %% of the %s %.4f\n", r.greedy_rate, pct.back(),
                  refs[0].name.c_str(), pct_bound.back(), refs[1].name.c_str(), refs[1].rate);
    }
  }
  if (o.trials > 1) {
    std::printf("summary: %d trials, %zu converged (mean %.0f iterations), %d not converged, %d failed; "
                "%% of sinusoid %.1f +- %.1f; %% of bound %.1f +- %.1f\n",
                o.trials, iters.size(), mean_of(iters), not_conv, failed, mean_of(pct), std_of(pct),
                mean_of(pct_bound), std_of(pct_bound));
  }
  std::printf("wall time %.3f s\n", wall);
  return failed ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hybridlearn: learn switching policies and decision boundaries of hybrid robots\n"
               "(O'Flaherty & Egerstedt, \"Low-Dimensional Learning for Complex Robots\")"};
  app.require_subcommand(1);
  TrainOptions o;
  auto* train = app.add_subcommand("train", "Learn one system with Algorithm 1 and report the greedy policy's rate");
  train->add_option("--system", o.system, "System to learn")->check(CLI::IsMember({"brockett"}))->capture_default_str();
  train->add_option("--boundaries", o.boundaries, "Number of decision boundaries eta")->capture_default_str();
  train->add_option("--controllers", o.controllers, "Number of primitive controllers k")->capture_default_str();
  train->add_option("--seed", o.seed, "Random seed (controllers, boundaries and the learner's choices)")->capture_default_str();
  train->add_option("--trials", o.trials, "Learners to run; trial i > 1 uses a seed derived from (seed, i)")->capture_default_str();
  train->add_option("--mode", o.mode, "Reading of the paper: value (default) or literal (see docs/algorithm.md)")
      ->check(CLI::IsMember({"value", "literal"}))->capture_default_str();
  train->add_option("--integrator", o.integrator, "analytic (exact segments) or cvode (SUNDIALS, root finding)")
      ->check(CLI::IsMember({"analytic", "cvode"}))->capture_default_str();
  train->add_option("--trace", o.trace, "Write one CSV row per boundary hit of the first learner to this file");
  train->add_option("--exploration", o.exploration, "Override the mode's exploration rule: value or per-pair");
  train->add_option("--boundary-step", o.boundary_step, "Override the mode's boundary step: local, literal or frozen");
  train->add_option("--reward", o.reward, "Segment reward: mean (default) or integral");
  train->add_option("--alpha", o.params.alpha, "Learning rate alpha of (10)")->capture_default_str();
  train->add_option("--gamma", o.params.gamma, "Discount gamma of (10)")->capture_default_str();
  train->add_option("--c", o.params.c, "Boundary step size c")->capture_default_str();
  train->add_option("--delta-p", o.params.delta_p, "Boundary probe size |dp|")->capture_default_str();
  train->add_option("--sigma-n2", o.params.sigma_n2, "Variance window sigma_n^2 (updates)")->capture_default_str();
  train->add_option("--sigma-th2", o.params.sigma_th2, "Exploitation threshold sigma_th^2")->capture_default_str();
  train->add_option("--sigma-inf2", o.params.sigma_inf2, "Variance of under-visited pairs sigma_inf^2")->capture_default_str();
  train->add_option("--max-hits", o.params.max_hits, "Learning hits before giving up")->capture_default_str();
  train->add_option("--post-hits", o.params.post_convergence_hits, "Learning hits after convergence")->capture_default_str();
  train->add_option("--converge-window", o.params.converge_window, "Exploiting hits that make a limit cycle")->capture_default_str();
  train->add_option("--eval-hits", o.params.eval_hits, "Hits the greedy rate is measured over")->capture_default_str();
  train->add_option("--rtol", o.rtol, "CVODE relative tolerance")->capture_default_str();
  train->add_option("--atol", o.atol, "CVODE absolute tolerance")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (*train) return run_train(o);
  } catch (const hl::Error& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hybridlearn: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
