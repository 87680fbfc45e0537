#include "train.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include <unistd.h>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/sweep/runner.hpp"

namespace hybridlearn::cli {
namespace {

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

std::int64_t root_value(const char* key, const std::string& text) {
  try {
    return as_integer(parse_value(*find_key(sweep_root_keys(), key), text));
  } catch (const ValidationError& e) {
    throw ValidationError(std::string("--") + key, e.reason());
  }
}

// --seed (or a --trial-seed) as given, up to 2^64 - 1: results.csv prints learner seeds that
// large. The schema's seed key is a TOML integer (at most 2^63 - 1), so anything that is not plain
// digits within range gets the schema's own error.
std::uint64_t seed_value(const std::string& text, const std::string& flag = "--seed") {
  const bool digits = !text.empty() && text.size() <= 20 &&
                      std::all_of(text.begin(), text.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
  if (digits) {
    errno = 0;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
    if (errno == 0 && *end == '\0') return v;
    if (errno == ERANGE) throw ValidationError(flag, "must be at most 18446744073709551615, got '" + text + "'");
  }
  if (flag != "--seed") throw ValidationError(flag, "expected a seed (digits, at most 18446744073709551615), got '" + text + "'");
  return static_cast<std::uint64_t>(root_value("seed", text));
}

struct Tally {
  std::vector<double> iters, steady_iters, target_hits, rates, pct, pct_bound;
  int failed = 0, not_conv = 0;
  long hits = 0, steps = 0, rhs = 0;
};

// One trial's line after "trial i (seed s): ".
std::string trial_line(const LaneResult& r, const LearnerParams& p, const std::vector<ReferenceRate>& refs,
                       const RateDisplay& rd, Tally& t) {
  std::string line = r.periodic ? "converged after " + std::to_string(r.periodic_iterations) + " iterations"
                                 : "not converged within " + std::to_string(p.max_hits) + " hits";
  line += r.steady ? ", steady from hit " + std::to_string(r.steady_iterations) : ", not steady";
  char buf[256];
  if (p.evaluate_every > 0) {
    std::snprintf(buf, sizeof buf, ", rate >= %g held from hit ", p.target_rate);
    line += r.hits_to_target >= 0 ? buf + std::to_string(r.hits_to_target) : ", target rate not held";
  }
  std::snprintf(buf, sizeof buf, "; greedy rate %.4f", r.greedy_rate);
  line += buf;
  if (r.tune_start >= 0) {
    std::snprintf(buf, sizeof buf, " (cycle tuned from hit %ld: %ld of %ld moves kept, last measured %.4f)", r.tune_start,
                  r.tune_accepted, r.tune_trials, r.tune_rate);
    line += buf;
  }
  if (rd.scale > 0.0) {
    std::snprintf(buf, sizeof buf, " %s = %.3f %s, %.1f %% of the %s %.3f %s", rd.unit.c_str(), rd.scale * r.greedy_rate,
                  rd.shown_unit.c_str(), 100.0 * r.greedy_rate / refs[0].rate, refs[0].name.c_str(), rd.scale * refs[0].rate,
                  rd.shown_unit.c_str());
    line += buf;
    t.pct.push_back(100.0 * r.greedy_rate / refs[0].rate);
  }
  if (refs.size() >= 2) {
    t.pct.push_back(100.0 * r.greedy_rate / refs[0].rate);
    t.pct_bound.push_back(100.0 * r.greedy_rate / refs[1].rate);
    std::snprintf(buf, sizeof buf, " = %.1f %% of the %s, %.1f %% of the %s %.4f", t.pct.back(), refs[0].name.c_str(),
                  t.pct_bound.back(), refs[1].name.c_str(), refs[1].rate);
    line += buf;
  }
  return line;
}

void print_summary(const Tally& t, int trials, const RateDisplay& rd, const std::vector<ReferenceRate>& refs) {
  // "3 converged (mean 313 iterations)", or "0 converged" (no mean of nothing).
  auto counted = [](std::size_t n, const std::string& what, const char* mean_format, double mean) {
    if (n == 0) return "0 " + what;
    char buf[64];
    std::snprintf(buf, sizeof buf, mean_format, mean);
    return std::to_string(n) + " " + what + " (" + buf + ")";
  };
  std::printf("summary: %d trials, %s, %d not converged, %s, %d failed; greedy rate %.4f +- %.4f", trials,
              counted(t.iters.size(), "converged", "mean %.0f iterations", mean_of(t.iters)).c_str(), t.not_conv,
              counted(t.steady_iters.size(), "steady", "mean from hit %.0f", mean_of(t.steady_iters)).c_str(), t.failed,
              mean_of(t.rates), std_of(t.rates));
  if (rd.scale > 0.0)
    std::printf(" %s = %.3f +- %.3f %s; %% of the %s %.1f +- %.1f", rd.unit.c_str(), rd.scale * mean_of(t.rates),
                rd.scale * std_of(t.rates), rd.shown_unit.c_str(), refs[0].name.c_str(), mean_of(t.pct), std_of(t.pct));
  else if (!t.pct.empty())
    std::printf("; %% of sinusoid %.1f +- %.1f; %% of bound %.1f +- %.1f", mean_of(t.pct), std_of(t.pct),
                mean_of(t.pct_bound), std_of(t.pct_bound));
  std::printf("\n");
}

void print_target_summary(const Tally& t, const LearnerParams& p) {
  std::printf("evaluations every %ld hits: %zu of %zu trials held rate >= %g (mean from hit %.0f)\n", p.evaluate_every,
              t.target_hits.size(), t.rates.size(), p.target_rate, mean_of(t.target_hits));
}

// learner,seed,hit,greedy_rate: each learner's evaluations during learning, then its final one.
void write_evaluations(const std::string& path, const LearnerParams& p, const std::vector<LaneResult>& results) {
  std::ofstream out(path, std::ios::binary);
  out << "learner,seed,hit,greedy_rate,final\n";
  char buf[64];
  for (std::size_t i = 0; i < results.size(); ++i) {
    const LaneResult& r = results[i];
    const std::string who = std::to_string(i) + "," + std::to_string(r.seed) + ",";
    for (std::size_t j = 0; j < r.evaluation_rates.size(); ++j) {
      std::snprintf(buf, sizeof buf, "%.17g", r.evaluation_rates[j]);
      out << who << (static_cast<long>(j) + 1) * p.evaluate_every << "," << buf << ",0\n";
    }
    std::snprintf(buf, sizeof buf, "%.17g", r.greedy_rate);
    if (!r.failed()) out << who << r.learning_hits << "," << buf << ",1\n";
  }
  out.close();
  if (!out) throw ValidationError("--evaluations", "cannot write '" + path + "'");
}

void write_results(const std::string& path, const SweepConfig& c, const std::vector<std::string>& rows) {
  std::ofstream out(path, std::ios::binary);
  out << results_header(c.coord_names, c.wall_time) << "\n";
  for (const auto& r : rows) out << r;
  out.close();
  if (!out) throw ValidationError("--results", "cannot write '" + path + "'");
}

// The learners that finished (a cancelled run leaves some out), in index order.
void write_policy_file(const std::string& path, const std::vector<PolicyRecord>& policies) {
  std::vector<PolicyRecord> kept;
  for (const PolicyRecord& r : policies)
    if (r.policy.eta > 0) kept.push_back(r);
  try {
    write_policies(path, kept);
  } catch (const ValidationError& e) {
    throw ValidationError("--policy", e.culprit() + ": " + e.reason());
  }
}

}  // namespace

// The one-point sweep the flags describe (errors name flags).
SweepConfig train_config(const TrainOptions& o) {
  Settings s = o.flags.given();
  if (!s.count("system.name")) s["system.name"] = Setting{system_registry().front().name, 0};  // the first built-in
  const std::uint64_t seed = seed_value(o.seed);
  const int trials = static_cast<int>(root_value("trials", o.trials));
  const int batch = static_cast<int>(root_value("batch", o.batch));
  if (o.threads < 0) throw ValidationError("--threads", "must be >= 0 (0 = all hardware threads)");
  std::vector<std::uint64_t> trial_seeds;
  for (const std::string& t : o.trial_seeds) trial_seeds.push_back(seed_value(t, "--trial-seed"));
  try {
    SweepConfig c = single_point_sweep(std::move(s), seed, trials, SeedScheme::per_trial, batch);
    if (!trial_seeds.empty()) set_trial_seeds(c, std::move(trial_seeds), "--trial-seed");
    return c;
  } catch (const ValidationError& e) {
    rethrow_as_flag(e);
  }
}

void add_problem_options(CLI::App& sub, TrainOptions& o) {
  std::string systems;
  for (const auto& d : system_registry()) systems += (systems.empty() ? "" : ", ") + d.name;
  KeySpec system{"name", KeyType::choice};
  system.doc = "system to learn: " + systems;
  system.default_text = system_registry().front().name;
  o.flags.add(sub, "system", {system});
  o.flags.add_system_keys(sub);
  // Text, checked against the sweep's root keys (train_config); shown as the integers they are.
  CLI::Option* seed = sub.add_option("--seed", o.seed, "Base seed: trial i (from 0) learns with seed derive_seed(seed, i), "
                                                      "whatever --trials is (controllers, boundaries and the learner's choices)")
                          ->capture_default_str()
                          ->type_name("INT");
  CLI::Option* trials = sub.add_option("--trials", o.trials, "Learners to run (trials 0 .. N-1 of --seed)")
                            ->capture_default_str()
                            ->type_name("INT");
  sub.add_option("--trial-seed", o.trial_seeds,
                 "Run learners with exactly these seeds (e.g. a results.csv row's seed column), one trial each")
      ->delimiter(',')
      ->type_name("INT")
      ->excludes(seed)
      ->excludes(trials);
  sub.add_option("--threads", o.threads, "Worker threads (0: all)")->capture_default_str();
  sub.add_option("--batch", o.batch, "Learners per structure-of-arrays batch")->capture_default_str()->type_name("INT");
  o.flags.add(sub, "learner", learner_key_specs());
  o.flags.add(sub, "integrator", integrator_keys());
}

namespace {
// Progress on stderr while train runs: the boundary hits the batches have taken (counted as they
// happen, TrainControl::hits) against the most the run can take, learners done, and the time left
// at that pace. Learners that converge stop early, so the count and the time left are bounds.
// A bar redrawn every second on a terminal, a line every 10 s otherwise; nothing before then.
class TrainProgress {
 public:
  TrainProgress(int total, long most_hits)
      : total_(total), most_(std::max(1L, most_hits)), tty_(::isatty(STDERR_FILENO) != 0),
        thread_([this] { loop(); }) {}
  ~TrainProgress() { finish(); }
  std::atomic<long> hits{0};
  void learner_done() { ++done_; }
  void finish() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
    if (shown_ && tty_) std::fputc('\n', stderr);
  }

 private:
  void loop() {
    const auto t0 = std::chrono::steady_clock::now();
    const auto period = std::chrono::seconds(tty_ ? 1 : 10);
    std::unique_lock<std::mutex> lock(mutex_);
    while (!wake_.wait_for(lock, period, [this] { return stop_; }))
      show(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  void show(double elapsed) {
    const long h = hits.load(std::memory_order_relaxed);
    const double frac = std::min(1.0, static_cast<double>(h) / static_cast<double>(most_));
    const double left = frac > 0.0 ? elapsed * (1.0 - frac) / frac : 0.0;
    if (tty_) {
      const int filled = static_cast<int>(frac * 20.0);
      std::fprintf(stderr, "\rtrain: [%s%s] %3.0f %% of <= %.3g hits, %d/%d learners done, %.0f s, <= %.0f s left   ",
                   std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(20 - filled), '.').c_str(), 100.0 * frac,
                   static_cast<double>(most_), done_.load(), total_, elapsed, left);
    } else {
      std::fprintf(stderr, "train: %ld of at most %ld hits (%.0f %%, %.3g hits/s), %d/%d learners done, %.0f s, "
                   "at most %.0f s left\n", h, most_, 100.0 * frac, static_cast<double>(h) / elapsed, done_.load(),
                   total_, elapsed, left);
    }
    std::fflush(stderr);
    shown_ = true;
  }
  int total_;
  long most_;
  bool tty_, shown_ = false, stop_ = false;
  std::atomic<int> done_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread thread_;
};
}  // namespace

void add_train_options(CLI::App& sub, TrainOptions& o) {
  add_problem_options(sub, o);
  sub.add_flag("--list-trials", o.list_trials, "Print every trial's line (by default only up to 20 trials)");
  sub.add_option("--trace", o.trace, "Write one CSV row per boundary hit of the first learner to this file");
  sub.add_option("--results", o.results, "Write every learner's row, as a sweep's results.csv has it, to this file");
  sub.add_option("--evaluations", o.evaluations,
                 "Write every learner's evaluation rates (needs --evaluate-every > 0) to this CSV file");
  sub.add_option("--policy", o.policy,
                 "Write every learner's final policy (boundaries, Q table, greedy map) to this JSON file; "
                 "simulate --policy flies it");
}

int run_train(const TrainOptions& o) {
  const SweepConfig c = train_config(o);
  try {
    check_learnable(c);
  } catch (const ValidationError& e) {
    rethrow_as_flag(e);
  }
  const SweepPoint& pt = c.points[0];
  if (!o.policy.empty()) {  // before learning, so that a bad path loses nothing
    const std::string dir = o.policy.find('/') == std::string::npos ? "." : o.policy.substr(0, o.policy.rfind('/') + 1);
    if (::access(dir.c_str(), W_OK) != 0)
      throw ValidationError("--policy", "cannot write '" + o.policy + "': " + std::strerror(errno));
  }
  if (!o.evaluations.empty() && pt.params.evaluate_every <= 0)
    throw ValidationError("--evaluations", "needs --evaluate-every > 0");
  std::vector<int> all(static_cast<std::size_t>(c.trials));
  for (int i = 0; i < c.trials; ++i) all[static_cast<std::size_t>(i)] = i;
  std::vector<LaneResult> results(all.size());
  std::vector<std::string> rows(all.size());
  RunOptions ro;
  ro.threads = o.threads;
  ro.trace_file = o.trace;
  ro.trace_culprit = "--trace";
  std::vector<PolicyRecord> policies(all.size());
  if (!o.policy.empty()) ro.on_policy = [&](const PolicyRecord& r) { policies[static_cast<std::size_t>(r.learner)] = r; };
  // The header first, so that a long run says what it runs before it ends.
  const std::string system = to_string(pt.settings.at("system.name").value);
  const std::string& mode = pt.mode;
  const LearnerParams& p = pt.params;
  std::printf("hybridlearn train: system=%s %s mode=%s (exploration=%s, boundary-step=%s, reward=%s) "
              "integrator=%s seed=%llu trials=%d\n",
              system.c_str(), pt.summary.c_str(), mode.c_str(), std::string(to_string(p.exploration)).c_str(),
              std::string(to_string(p.step)).c_str(), std::string(to_string(p.reward)).c_str(), pt.integrator.name.c_str(),
              static_cast<unsigned long long>(c.seed), c.trials);
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  const long per_learner = (p.max_hits + p.eval_burn_in_hits + p.eval_hits) * p.lanes;
  TrainProgress progress(c.trials, per_learner * c.trials);
  ro.hits = &progress.hits;
  run_learners(c, all, ro, [&](int i, const std::string& row, const LaneResult& r) {
    results[static_cast<std::size_t>(i)] = r;
    rows[static_cast<std::size_t>(i)] = row;
    progress.learner_done();
  });
  progress.finish();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!o.results.empty()) write_results(o.results, c, rows);
  if (!o.evaluations.empty()) write_evaluations(o.evaluations, p, results);
  if (!o.policy.empty()) write_policy_file(o.policy, policies);

  const std::vector<ReferenceRate> refs = pt.system->references();
  const RateDisplay& rd = pt.rate_display;
  Tally t;
  for (int i = 0; i < c.trials; ++i) {
    const LaneResult& r = results[static_cast<std::size_t>(i)];
    t.hits += r.learning_hits;
    t.steps += r.integrator_steps;
    t.rhs += r.rhs_evals;
    const auto seed = static_cast<unsigned long long>(r.seed);
    if (r.failed()) {
      ++t.failed;
      std::printf("trial %d (seed %llu): FAILED: %s\n", i + 1, seed, r.failure.c_str());
      continue;
    }
    if (r.periodic) t.iters.push_back(static_cast<double>(r.periodic_iterations));
    else ++t.not_conv;
    if (r.steady) t.steady_iters.push_back(static_cast<double>(r.steady_iterations));
    if (r.hits_to_target >= 0) t.target_hits.push_back(static_cast<double>(r.hits_to_target));
    t.rates.push_back(r.greedy_rate);
    const std::string line = trial_line(r, p, refs, rd, t);
    if (c.trials <= 20 || o.list_trials) std::printf("trial %d (seed %llu): %s\n", i + 1, seed, line.c_str());
  }
  if (c.trials > 1) print_summary(t, c.trials, rd, refs);
  if (p.evaluate_every > 0) print_target_summary(t, p);
  std::printf("wall time %.3f s (%ld learning updates, %.3g updates/s; %.1f integrator steps and %.1f right-hand "
              "sides per update, evaluation included)\n",
              wall, t.hits, t.hits / wall, static_cast<double>(t.steps) / std::max(1L, t.hits),
              static_cast<double>(t.rhs) / std::max(1L, t.hits));
  return t.failed ? 1 : 0;
}

}  // namespace hybridlearn::cli
