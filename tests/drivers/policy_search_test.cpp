// The policy search (drivers/policy_search.hpp): against every table of a small problem, the same
// numbers whatever the threads and batch size, and errors that name the option.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "hybridlearn/drivers/policy_search.hpp"
#include "hybridlearn/integrators/factory.hpp"
#include "test_util.hpp"

namespace hybridlearn {
namespace {

LearnerParams short_eval() {
  LearnerParams p;
  p.eval_burn_in_hits = 20;
  p.eval_hits = 200;
  return p;
}

// Brockett with eta = 4, k = 8: few enough tables (|E(s)| ~ 4 per face, 8 at the start) to
// evaluate every one; the search must come within 2 % of the best of them without seeing them all.
TEST(PolicySearch, ComesWithinTwoPercentOfTheExhaustiveBest) {
  BrockettSetup setup;
  setup.controllers = 8;
  const LearningProblem problem = make_brockett_problem(setup, 5, testing::brockett());
  const auto f = make_integrator_factory(IntegratorSpec{"analytic"});
  const LearnerParams p = short_eval();
  SearchOptions o;
  o.population = 64;
  o.generations = 8;
  o.search_offsets = false;
  o.final_eval_hits = p.eval_hits;  // one measure for both paths
  // Every table, with the search's first preference (uniform over E(s)) at corners.
  const LearnerBatch one({problem}, {p}, {0});
  const int k = one.shape().k, states = one.shape().states();
  auto pref = std::make_shared<std::vector<double>>(static_cast<std::size_t>(states * k), 0.0);
  std::vector<std::vector<int>> valid(static_cast<std::size_t>(states));
  for (int s = 0; s < states; ++s)
    for (int a = 0; a < k; ++a)
      if (one.is_valid(0, s, a)) valid[static_cast<std::size_t>(s)].push_back(a);
  for (int s = 0; s < states; ++s)
    for (int a : valid[static_cast<std::size_t>(s)]) (*pref)[static_cast<std::size_t>(s * k + a)] = 1.0 / valid[static_cast<std::size_t>(s)].size();
  std::vector<PolicyCandidate> all(1);
  for (int s = 0; s < states; ++s) {
    std::vector<PolicyCandidate> next;
    for (const auto& c : all)
      for (int a : valid[static_cast<std::size_t>(s)]) {
        PolicyCandidate d = c;
        d.table.push_back(a);
        next.push_back(d);
      }
    all.swap(next);
  }
  for (auto& c : all) {
    c.preference = pref;
    for (int i = 0; i < 4; ++i) c.offsets.push_back(one.offsets[one.at(i, 0)]);
  }
  ASSERT_GT(all.size(), 500u);
  const std::vector<double> rates = evaluate_policies(problem, p, f, all, o);
  const double best = *std::max_element(rates.begin(), rates.end());
  const SearchResult r = search_policy(problem, p, f, o, 3);
  EXPECT_GT(best, 0.1);  // some loop makes progress (0.263 at this seed)
  EXPECT_GE(r.ceiling, 0.98 * best) << "exhaustive best " << best << " over " << all.size() << " tables";
  EXPECT_LT(r.evaluations, static_cast<long>(all.size()));
}

TEST(PolicySearch, SameNumbersWhateverTheThreadsAndBatchSize) {
  SearchOptions a;
  a.population = 40;
  a.generations = 4;
  a.final_eval_hits = 300;
  a.threads = 1;
  a.chunk_lanes = 64;
  SearchOptions b = a;
  b.threads = 2;
  b.chunk_lanes = 7;
  const auto problem = [] {
    BrockettSetup s;
    return make_brockett_problem(s, 17, testing::brockett());
  }();
  const auto f = make_integrator_factory(IntegratorSpec{"analytic"});
  const SearchResult ra = search_policy(problem, short_eval(), f, a, 9), rb = search_policy(problem, short_eval(), f, b, 9);
  EXPECT_EQ(ra.ceiling, rb.ceiling);
  EXPECT_EQ(ra.generation_best, rb.generation_best);
  EXPECT_EQ(ra.best.table, rb.best.table);
  EXPECT_EQ(ra.best.offsets, rb.best.offsets);
  EXPECT_EQ(ra.hits, rb.hits);
  // The search improves on its first generation, and the finalists' measure is the best's own.
  EXPECT_GE(ra.generation_best.back(), ra.generation_best.front());
  const std::vector<double> again = evaluate_policies(problem, [] {
    LearnerParams p = short_eval();
    p.eval_hits = 300;
    return p;
  }(), f, {ra.best}, a);
  EXPECT_EQ(again[0], ra.ceiling);
}

TEST(PolicySearch, BadOptionsNameThemselves) {
  auto culprit = [](auto edit) {
    SearchOptions o;
    edit(o);
    return testing::culprit_of([&] { check_search_options(o); });
  };
  EXPECT_EQ(culprit([](SearchOptions& o) { o.population = 1; }), "population");
  EXPECT_EQ(culprit([](SearchOptions& o) { o.generations = 0; }), "generations");
  EXPECT_EQ(culprit([](SearchOptions& o) { o.elite_fraction = 0; }), "elite_fraction");
  EXPECT_EQ(culprit([](SearchOptions& o) { o.smoothing = 1.5; }), "smoothing");
  EXPECT_EQ(culprit([](SearchOptions& o) { o.final_eval_hits = 0; }), "final_eval_hits");
  EXPECT_EQ(culprit([](SearchOptions&) {}), "(no ValidationError)");
}

// The keys are SearchOptions' members: no key, the defaults; each key, its member; a bad value
// or an unknown key names the key.
TEST(PolicySearch, KeysSetTheirOptionsAndNameThemselves) {
  const SearchOptions d = search_options_of({}), o0{};
  EXPECT_EQ(d.population, o0.population);
  EXPECT_EQ(d.generations, o0.generations);
  EXPECT_EQ(d.final_eval_hits, o0.final_eval_hits);
  EXPECT_EQ(d.search_offsets, o0.search_offsets);
  const std::vector<std::pair<std::string, KeyValue>> given{
      {"ceiling", true},         {"population", std::int64_t{12}},     {"generations", std::int64_t{3}},
      {"elite_fraction", 0.25},  {"smoothing", 0.5},                   {"final_eval_hits", std::int64_t{99}},
      {"finalists", std::int64_t{2}}, {"search_offsets", false}};
  const SearchOptions o = search_options_of(given);
  EXPECT_EQ(search_key_values(o), given);  // every key, read back as it was written
  EXPECT_TRUE(o.ceiling);
  EXPECT_EQ(o.population, 12);
  EXPECT_EQ(o.generations, 3);
  EXPECT_EQ(o.elite_fraction, 0.25);
  EXPECT_EQ(o.smoothing, 0.5);
  EXPECT_EQ(o.final_eval_hits, 99);
  EXPECT_EQ(o.finalists, 2);
  EXPECT_FALSE(o.search_offsets);
  EXPECT_EQ(testing::culprit_of([] { search_options_of({{"population", std::int64_t{1}}}); }), "population");
  EXPECT_EQ(testing::culprit_of([] { search_options_of({{"smoothing", 0.0}}); }), "smoothing");
  EXPECT_EQ(testing::culprit_of([] { search_options_of({{"generatons", std::int64_t{2}}}); }), "generatons");
}

}  // namespace
}  // namespace hybridlearn
