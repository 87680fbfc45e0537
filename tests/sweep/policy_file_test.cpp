// Policy files: a learner's final policy survives the file bit for bit, a tampered one is refused
// by what is wrong, and its flight agrees with the system's closed form between hits and with the
// rate the learner's own evaluation measured.
#include "hybridlearn/sweep/policy_file.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "hybridlearn/sweep/runner.hpp"

namespace hybridlearn {
namespace {

std::vector<PolicyRecord> train_policies(Settings s, int trials, std::vector<LaneResult>* results = nullptr) {
  const SweepConfig c = single_point_sweep(std::move(s), 1, trials, SeedScheme::per_trial, 8);
  std::vector<int> all;
  for (int i = 0; i < trials; ++i) all.push_back(i);
  std::vector<PolicyRecord> out(static_cast<std::size_t>(trials));
  if (results) results->resize(static_cast<std::size_t>(trials));
  RunOptions ro;
  ro.on_policy = [&](const PolicyRecord& r) { out[static_cast<std::size_t>(r.learner)] = r; };
  run_learners(c, all, ro, [&](int i, const std::string&, const LaneResult& r) {
    if (results) (*results)[static_cast<std::size_t>(i)] = r;
  });
  return out;
}

Settings brockett() { return Settings{{"system.name", Setting{std::string("brockett"), 0}}}; }

std::string temp_path(const char* name) {
  return testing::TempDir() + "policy_" + std::to_string(::getpid()) + "_" + name + ".json";
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

TEST(PolicyFile, RoundTripsEveryValueBitForBit) {
  const std::vector<PolicyRecord> recs = train_policies(brockett(), 3);
  const std::string path = temp_path("roundtrip");
  write_policies(path, recs);
  const std::vector<PolicyRecord> back = read_policies(path);
  ASSERT_EQ(back.size(), recs.size());
  for (std::size_t i = 0; i < recs.size(); ++i) {
    EXPECT_EQ(back[i].learner, recs[i].learner);
    EXPECT_EQ(back[i].seed, recs[i].seed);
    EXPECT_EQ(back[i].system, "brockett");
    EXPECT_EQ(back[i].settings.size(), recs[i].settings.size());
    for (const auto& [key, set] : recs[i].settings) EXPECT_EQ(back[i].settings.at(key).value, set.value) << key;
    const Policy &p = recs[i].policy, &q = back[i].policy;
    EXPECT_EQ(q.eta, 4);
    EXPECT_EQ(q.k, 32);
    EXPECT_TRUE(same_bits(q.offsets, p.offsets));
    EXPECT_TRUE(same_bits(q.normals, p.normals));
    EXPECT_TRUE(same_bits(q.controllers, p.controllers));
    EXPECT_TRUE(same_bits(q.q, p.q));
    EXPECT_EQ(q.greedy, p.greedy);
  }
  std::remove(path.c_str());
}

TEST(PolicyFile, RefusesAGreedyMapItsTableDoesNotGive) {
  std::vector<PolicyRecord> recs = train_policies(brockett(), 1);
  PolicyRecord r = recs[0];
  r.policy.greedy[0] = (r.policy.greedy[0] + 1) % r.policy.k;
  try {
    fly_policy(r, FlightOptions{10, 30});
    FAIL() << "a tampered greedy map was flown";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "policy");
    EXPECT_NE(e.reason().find("greedy entry 0"), std::string::npos) << e.reason();
  }
  r = recs[0];
  r.policy.q.pop_back();
  EXPECT_THROW(fly_policy(r, FlightOptions{10, 30}), ValidationError);
}

TEST(PolicyFile, RefusesAFileThatIsNotOne) {
  const std::string path = temp_path("bad");
  std::ofstream(path) << R"({"format": "something-else", "learners": []})";
  try {
    read_policies(path);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "--policy " + path);
    EXPECT_NE(e.reason().find("not a hybridlearn policy file"), std::string::npos);
  }
  std::ofstream(path) << R"({"format": "hybridlearn-policy", "version": 1, "learners": [{"learner": 0}]})";
  EXPECT_THROW(read_policies(path), ValidationError);
  std::remove(path.c_str());
}

// Brockett's flow under a constant u is closed-form (x_I linear, x_E quadratic in t): every
// frame must be that flow from the hit before it (RK4 is exact on it up to rounding), and the
// hit states must lie on the boundary their segment ends at.
TEST(PolicyFlight, FramesFollowTheClosedFormFromEachHit) {
  const std::vector<PolicyRecord> recs = train_policies(brockett(), 1);
  const PolicyFlight f = fly_policy(recs[0], FlightOptions{40, 25});
  ASSERT_TRUE(f.failure.empty()) << f.failure;
  ASSERT_EQ(f.hits, 40);
  ASSERT_EQ(f.columns.size(), 4u);  // x_I1, x_I2, x_E1, r
  const std::size_t w = f.columns.size();
  const Policy& p = recs[0].policy;
  ASSERT_FALSE(f.t.empty());
  for (std::size_t r = 0; r < f.t.size(); ++r) {
    EXPECT_DOUBLE_EQ(f.t[r], static_cast<double>(r) / 25.0);
    const int seg = f.segment[r] - 1;
    const double t0 = f.hit_t[static_cast<std::size_t>(seg)];
    const double* x0 = &f.hit_x[static_cast<std::size_t>(seg) * w];
    const int a = f.controller[r] - 1;
    ASSERT_EQ(f.hit_controller[static_cast<std::size_t>(seg)], a + 1);
    const double u1 = p.controllers[static_cast<std::size_t>(a * 2)], u2 = p.controllers[static_cast<std::size_t>(a * 2 + 1)];
    const double tau = f.t[r] - t0;
    const double x1 = x0[0] + u1 * tau, x2 = x0[1] + u2 * tau;
    // dx_E/dt = x1 u2 - x2 u1 (systems/brockett.hpp), and x1 u2 - x2 u1 is constant along the flow.
    const double xe = x0[2] + (x0[0] * u2 - x0[1] * u1) * tau;
    EXPECT_NEAR(f.x[r * w + 0], x1, 1e-12);
    EXPECT_NEAR(f.x[r * w + 1], x2, 1e-12);
    EXPECT_NEAR(f.x[r * w + 2], xe, 1e-11);
  }
}

// Once on its cycle, the flight's reward rate is what the learner's own greedy evaluation found.
TEST(PolicyFlight, RateOnItsCycleIsTheTrainedGreedyRate) {
  std::vector<LaneResult> results;
  const std::vector<PolicyRecord> recs = train_policies(brockett(), 2, &results);
  for (std::size_t i = 0; i < recs.size(); ++i) {
    ASSERT_TRUE(results[i].periodic) << "learner " << i << " found no cycle";
    const PolicyFlight f = fly_policy(recs[i], FlightOptions{2400, 1});
    ASSERT_EQ(f.hits, 2400);
    const std::size_t w = f.columns.size(), rr = w - 1, a = 400, b = 2400;
    const double rate = (f.hit_x[b * w + rr] - f.hit_x[a * w + rr]) / (f.hit_t[b] - f.hit_t[a]);
    EXPECT_NEAR(rate, results[i].greedy_rate, 1e-3 * std::abs(results[i].greedy_rate)) << "learner " << i;
    EXPECT_EQ(recs[i].greedy_rate, results[i].greedy_rate);
  }
}

TEST(PolicyFlight, RefusesHitsAndFpsOutOfRange) {
  const std::vector<PolicyRecord> recs = train_policies(brockett(), 1);
  try {
    fly_policy(recs[0], FlightOptions{0, 30});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "hits");
  }
  try {
    fly_policy(recs[0], FlightOptions{10, 0.0});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "fps");
  }
}

}  // namespace
}  // namespace hybridlearn
