// Running sweeps: rows equal the batch trainer's own results, and resuming, sharding + merging,
// thread counts and batch sizes all give byte-identical results.csv files.
#include "hybridlearn/sweep/runner.hpp"

#include <gtest/gtest.h>

#include "hybridlearn/base/simd_target.hpp"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/drivers/policy_search.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/sweep/results.hpp"
#include "hybridlearn/systems/brockett.hpp"

namespace hybridlearn {
namespace {
namespace fs = std::filesystem;

const char* kConfig = R"(name = "runner-test"
seed = 11
trials = 5
[system]
name = "brockett"
[learner]
max_hits = 3000
post_convergence_hits = 300
eval_hits = 300
[output]
wall_time = false
[grid]
"learner.mode" = ["value", "literal"]
"system.boundaries" = [4, 6]
)";

std::string fresh_dir(const std::string& name) {
  // Per process: ctest runs each test of this suite in its own process, in parallel.
  const std::string d = testing::TempDir() + "sweep_" + std::to_string(::getpid()) + "_" + name;
  fs::remove_all(d);
  return d;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

SweepSummary run(const SweepConfig& c, const std::string& dir, int threads = 2, int batch = 0, bool resume = false,
                 ShardSpec shard = {}, const std::atomic<bool>* cancel = nullptr,
                 std::function<void(const SweepProgress&)> progress = {}) {
  SweepOptions o;
  o.out_dir = dir;
  o.threads = threads;
  o.batch = batch;
  o.resume = resume;
  o.shard = shard;
  o.cancel = cancel;
  o.progress = std::move(progress);
  return run_sweep(c, o);
}

class SweepRunner : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    config_ = new SweepConfig(parse_sweep_config_text(kConfig, "runner.toml"));
    reference_dir_ = new std::string(fresh_dir("reference"));
    const SweepSummary s = run(*config_, *reference_dir_, 1, 1);
    ASSERT_EQ(s.total, 20);
    ASSERT_EQ(s.ran, 20);
    reference_ = new std::string(slurp(*reference_dir_ + "/results.csv"));
  }
  static void TearDownTestSuite() {
    delete config_;
    delete reference_dir_;
    delete reference_;
  }
  static SweepConfig* config_;
  static std::string* reference_dir_;
  static std::string* reference_;
};
SweepConfig* SweepRunner::config_ = nullptr;
std::string* SweepRunner::reference_dir_ = nullptr;
std::string* SweepRunner::reference_ = nullptr;

TEST_F(SweepRunner, RowsAreTheBatchTrainersResults) {
  // Point 0 = value mode, eta 4: the same learners `hybridlearn train --trials 5 --seed 11` runs.
  const ResultsTable t = read_results(*reference_dir_ + "/results.csv", "", 20, false);
  auto sys = std::make_shared<const BrockettSystem>();
  LearnerSource src;
  src.count = 5;
  src.problem = [&](int i) { return make_brockett_problem(BrockettSetup{}, derive_seed(11, i), sys); };
  src.params = [&](int) { return config_->points[0].params; };
  src.seed = [](int i) { return derive_seed(11, i); };
  const auto direct = train_parallel(src, [] { return std::make_unique<AnalyticIntegrator>(); }, ParallelOptions{});
  for (int i = 0; i < 5; ++i) {
    const std::string& row = t.rows.at(i);
    const auto f = split_csv_line(row.substr(0, row.size() - 1));
    EXPECT_EQ(f[3], std::to_string(direct[i].seed));
    EXPECT_EQ(f[4], "value");
    EXPECT_EQ(f[5], "4");
    EXPECT_EQ(std::stod(f[9]), direct[i].greedy_rate) << "learner " << i;
    EXPECT_EQ(f[7] == "1", direct[i].periodic);
    if (direct[i].periodic) {
      EXPECT_EQ(std::stol(f[8]), direct[i].periodic_iterations);
    }
    EXPECT_EQ(std::stol(f[12]), direct[i].learning_hits);
  }
  // The per-trial seeds pair every grid point with the same five problems.
  const auto f10 = split_csv_line(t.rows.at(10).substr(0, t.rows.at(10).size() - 1));
  EXPECT_EQ(f10[3], std::to_string(derive_seed(11, 0)));
  EXPECT_EQ(f10[4], "literal");
}

TEST_F(SweepRunner, BitIdenticalForThreadsAndBatchSizes) {
  for (auto [threads, batch] : {std::pair{2, 8}, std::pair{2, 3}, std::pair{1, 64}}) {
    const std::string d = fresh_dir("tb" + std::to_string(threads) + "_" + std::to_string(batch));
    run(*config_, d, threads, batch);
    EXPECT_EQ(slurp(d + "/results.csv"), *reference_) << threads << " threads, batch " << batch;
  }
}

// Points with different variance windows cannot share a batch (LearnerBatch's shape): a grid over
// sigma_n2 whose points would fall into one batch of 8 still runs, row for row as with batch 1.
TEST_F(SweepRunner, AGridOverTheVarianceWindowRunsWhateverTheBatch) {
  const SweepConfig c = parse_sweep_config_text(R"(name = "window"
seed = 3
trials = 3
[system]
name = "brockett"
[learner]
max_hits = 1500
post_convergence_hits = 100
eval_hits = 100
[output]
wall_time = false
[grid]
"learner.sigma_n2" = [3, 5]
)", "window.toml");
  const std::string one = fresh_dir("window1"), eight = fresh_dir("window8");
  run(c, one, 1, 1);
  run(c, eight, 2, 8);
  EXPECT_EQ(slurp(eight + "/results.csv"), slurp(one + "/results.csv"));
  EXPECT_EQ(read_results(eight + "/results.csv", "", 6, false).rows.size(), 6u);
}

// [output] policies: every row's learner has its policy file, with that row's seed and greedy
// rate, and the file flies.
TEST_F(SweepRunner, PoliciesAreWrittenBesideTheirRows) {
  const SweepConfig c = parse_sweep_config_text(R"(name = "policies"
seed = 4
trials = 3
[system]
name = "brockett"
[learner]
max_hits = 1500
post_convergence_hits = 100
eval_hits = 100
[output]
wall_time = false
policies = true
)", "policies.toml");
  const std::string d = fresh_dir("policies");
  run(c, d, 2, 2);
  const ResultsTable t = read_results(d + "/results.csv", "", 3, false);
  ASSERT_EQ(t.rows.size(), 3u);
  for (const auto& [i, row] : t.rows) {
    const LaneResult r = parse_result_row(split_csv_line(row.substr(0, row.size() - 1)), 0, false);
    const std::vector<PolicyRecord> p = read_policies(d + "/policies/learner-" + std::to_string(i) + ".json");
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].learner, i);
    EXPECT_EQ(p[0].seed, r.seed);
    EXPECT_EQ(p[0].greedy_rate, r.greedy_rate);
    EXPECT_TRUE(fly_policy(p[0], FlightOptions{20, 10}).failure.empty());
  }
}

TEST_F(SweepRunner, CancelledThenResumedEqualsUninterrupted) {
  const std::string d = fresh_dir("cancel");
  std::atomic<bool> stop{false};
  const SweepSummary s1 = run(*config_, d, 2, 2, false, {}, &stop, [&](const SweepProgress& p) {
    if (p.done >= 3) stop = true;
  });
  EXPECT_TRUE(s1.cancelled);
  EXPECT_LT(s1.ran, 20);
  EXPECT_GE(s1.ran, 3);
  // The partial file holds complete rows only.
  const ResultsTable partial = read_results(d + "/results.csv", "", 20, false);
  EXPECT_EQ(static_cast<int>(partial.rows.size()), s1.ran);
  const SweepSummary s2 = run(*config_, d, 2, 5, true);
  EXPECT_EQ(s2.resumed, s1.ran);
  EXPECT_EQ(s2.ran, 20 - s1.ran);
  EXPECT_FALSE(s2.cancelled);
  EXPECT_EQ(slurp(d + "/results.csv"), *reference_);
}

TEST_F(SweepRunner, ShardsMergeIntoTheUnshardedRun) {
  const std::string d = fresh_dir("shards");
  for (int i = 0; i < 3; ++i) {
    const SweepSummary s = run(*config_, d, 1, 0, false, {i, 3});
    EXPECT_EQ(s.total, i < 2 ? 7 : 6);
    EXPECT_EQ(s.dir, d + "/shard-" + std::to_string(i) + "-of-3");
  }
  const MergeSummary m = merge_sweeps({d}, d);
  EXPECT_EQ(m.shards, 3);
  EXPECT_EQ(m.learners, 20);
  EXPECT_EQ(slurp(d + "/results.csv"), *reference_);
}

// Each manifest names the SIMD target the kernels ran; a merge of shards that ran on different
// targets (whose serpent rows may differ in the last bits) says so instead of naming the first.
TEST_F(SweepRunner, ManifestNamesTheSimdTargetAndAMixedMergeSaysSo) {
  const std::string d = fresh_dir("simd");
  for (int i = 0; i < 2; ++i) run(*config_, d, 1, 0, false, {i, 2});
  const std::string m0 = d + "/shard-0-of-2/manifest.json";
  const std::string own = std::string(to_string(active_simd_target()));
  std::string text = slurp(m0);
  ASSERT_NE(text.find("\"simd_target\": \"" + own + "\""), std::string::npos) << text;
  const std::string other = own == "baseline" ? "avx512" : "baseline";
  text.replace(text.find("\"simd_target\": \"" + own + "\""), 17 + own.size(), "\"simd_target\": \"" + other + "\"");
  std::ofstream(m0) << text;
  merge_sweeps({d}, d + "/out");
  const std::string merged = slurp(d + "/out/manifest.json");
  const std::string a = std::min(own, other), b = std::max(own, other);
  EXPECT_NE(merged.find("\"simd_target\": \"mixed: " + a + ", " + b + "\""), std::string::npos) << merged;
}

TEST_F(SweepRunner, MergeRefusesShardsThatDoNotFit) {
  const std::string d = fresh_dir("badmerge");
  run(*config_, d, 1, 0, false, {0, 2});
  // A missing shard.
  try {
    merge_sweeps({d}, d + "/out");
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("shards missing: 1 (of 2)"), std::string::npos) << e.what();
  }
  // A shard of another configuration.
  const SweepConfig other = parse_sweep_config_text(std::string(kConfig) + "\n", "other.toml");
  std::string text = kConfig;
  text.replace(text.find("seed = 11"), 9, "seed = 12");
  const SweepConfig c12 = parse_sweep_config_text(text, "c12.toml");
  run(c12, d, 1, 0, false, {1, 2});
  try {
    merge_sweeps({d}, d + "/out");
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("is a shard of another configuration"), std::string::npos) << e.what();
  }
  // The same shard twice.
  try {
    merge_sweeps({d + "/shard-0-of-2", d + "/shard-0-of-2"}, d + "/out");
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("given twice"), std::string::npos) << e.what();
  }
}

TEST_F(SweepRunner, RefusesToOverwriteOrResumeAnotherSweep) {
  EXPECT_THROW(run(*config_, *reference_dir_), ValidationError);  // results.csv exists, no --resume
  std::string text = kConfig;
  text.replace(text.find("max_hits = 3000"), 15, "max_hits = 2000");
  const SweepConfig changed = parse_sweep_config_text(text, "changed.toml");
  try {
    run(changed, *reference_dir_, 1, 0, true);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("holds a sweep of another configuration"), std::string::npos) << e.what();
  }
  // Resuming a finished sweep runs nothing and changes nothing.
  const SweepSummary s = run(*config_, *reference_dir_, 1, 0, true);
  EXPECT_EQ(s.ran, 0);
  EXPECT_EQ(s.resumed, 20);
  EXPECT_EQ(slurp(*reference_dir_ + "/results.csv"), *reference_);
}

TEST_F(SweepRunner, ResumeRefusesATamperedFile) {
  const std::string d = fresh_dir("tamper");
  fs::create_directories(d);
  fs::copy(*reference_dir_ + "/manifest.json", d + "/manifest.json");
  std::string text = *reference_;
  text.replace(text.rfind("\n", text.size() - 2) + 1, 2, "3,");  // the last row claims to be learner 3 again
  std::ofstream(d + "/results.csv", std::ios::binary) << text;
  EXPECT_THROW(run(*config_, d, 1, 0, true), ValidationError);
  std::ofstream(d + "/results.csv", std::ios::binary) << reference_->substr(0, reference_->size() - 5);
  try {
    run(*config_, d, 1, 0, true);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("no newline"), std::string::npos) << e.what();
  }
}

// [search] ceiling = true: each row's ceiling is search_policy's for that learner's problem and
// seed, and pct_ceiling = 100 greedy_rate / ceiling; thread counts do not change a digit.
TEST(SweepCeiling, IsTheSearchsOwnForEachLearner) {
  const SweepConfig c = parse_sweep_config_text(R"(seed = 3
trials = 2
[system]
name = "brockett"
[learner]
max_hits = 2000
eval_hits = 300
[search]
ceiling = true
population = 16
generations = 2
final_eval_hits = 500
[output]
wall_time = false
)", "ceiling.toml");
  const std::string d1 = fresh_dir("ceiling1"), d2 = fresh_dir("ceiling2");
  run(c, d1, 1, 1);
  run(c, d2, 2, 2);
  EXPECT_EQ(slurp(d1 + "/results.csv"), slurp(d2 + "/results.csv"));
  const ResultsTable t = read_results(d1 + "/results.csv", "", 2, false);
  const SweepPoint& p = c.points[0];
  for (int i = 0; i < 2; ++i) {
    const LaneResult r = parse_result_row(split_csv_line(t.rows.at(i).substr(0, t.rows.at(i).size() - 1)), 0, false);
    const SearchResult s = search_policy(p.make_problem(c.seed_of(i)), p.params,
                                         [] { return std::make_unique<AnalyticIntegrator>(); }, p.search, c.seed_of(i));
    EXPECT_EQ(r.ceiling, s.ceiling) << "learner " << i;
    EXPECT_DOUBLE_EQ(r.pct_ceiling, 100.0 * r.greedy_rate / s.ceiling);
  }
}

TEST_F(SweepRunner, ParseShard) {
  EXPECT_EQ(parse_shard("2/5", "--shard").index, 2);
  EXPECT_EQ(parse_shard("2/5", "--shard").count, 5);
  for (const char* bad : {"5/5", "-1/3", "1", "a/b", "1/0", "1/2x"}) EXPECT_THROW(parse_shard(bad, "--shard"), ValidationError) << bad;
}

}  // namespace
}  // namespace hybridlearn
