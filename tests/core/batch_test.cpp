#include "hybridlearn/core/batch.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <random>
#include <set>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "test_util.hpp"

namespace hybridlearn {

TEST(LearnerBatch, BuffersAreAlignedAndPadded) {
  LearnerBatch b = testing::brockett_batch(5, 4, 32);
  EXPECT_EQ(b.lanes(), 5);
  EXPECT_EQ(b.stride(), 8);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.x.data()) % kAlignment, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.q.data()) % kAlignment, 0u);
  EXPECT_EQ(b.x.size(), static_cast<std::size_t>(b.shape().n_ode() * 8));  // strided: padded to 8 lanes
  // Lane-major tables hold the 5 lanes only: (eta + 1) k = 5 * 32 pairs each, one block per lane.
  EXPECT_EQ(b.q.size(), static_cast<std::size_t>(5 * 32 * 5));
  EXPECT_EQ(b.q_hist.size(), static_cast<std::size_t>(5 * 32 * 3 * 5));
  EXPECT_EQ(b.controllers.size(), static_cast<std::size_t>(32 * 2 * 5));
  EXPECT_EQ(b.pair_at(7, 3), static_cast<std::size_t>(3 * 160 + 7));
  EXPECT_EQ(b.hist_at(7, 2, 3), static_cast<std::size_t>((3 * 160 + 7) * 3 + 2));
  EXPECT_EQ(b.ctrl_at(4, 1, 3), static_cast<std::size_t>(3 * 64 + 4 * 2 + 1));
  EXPECT_TRUE(LearnerBatch::is_lane_major("q"));
  EXPECT_FALSE(LearnerBatch::is_lane_major("x"));
  EXPECT_EQ(b.active_count(), 5);  // padding lanes are not active
}

// A stride whose rows would lie a multiple of 2 KB apart gets one more block (L1 set aliasing).
TEST(LearnerBatch, StrideAvoidsRowsAMultipleOf2KBApart) {
  EXPECT_EQ(batch_stride(1), 8);
  EXPECT_EQ(batch_stride(64), 64);
  EXPECT_EQ(batch_stride(250), 264);
  EXPECT_EQ(batch_stride(256), 264);
  EXPECT_EQ(batch_stride(1024), 1032);
  for (int lanes = 1; lanes <= 4096; ++lanes) {
    const int s = batch_stride(lanes);
    ASSERT_GE(s, lanes);
    ASSERT_EQ(s % kLanePad, 0);
    ASSERT_NE(s % kAliasLanes, 0) << lanes;
  }
}

TEST(LearnerBatch, BadLearnerIsNamedWithItsIndex) {
  std::vector<LearningProblem> probs{testing::square_problem(), testing::square_problem()};
  probs[1].controllers.inputs(0, 0) = std::nan("");
  try {
    LearnerBatch b(probs, {LearnerParams{}, LearnerParams{}}, {1, 2});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "learner 2: controller 1");
  }
  LearnerParams bad;
  bad.alpha = std::nan("");
  try {
    LearnerBatch b({testing::square_problem()}, {bad}, {1});
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "learner 1: alpha");
  }
}

// A lane's numbers depend only on its seed: not on the batch size or its position in the batch.
template <class Integrator>
void expect_batch_independent() {
  LearnerParams p;
  p.post_convergence_hits = 500;
  LearnerBatch b1 = testing::brockett_batch(1, 4, 32, p), b7 = testing::brockett_batch(7, 4, 32, p),
               b64 = testing::brockett_batch(64, 4, 32, p);
  Integrator i1, i7, i64;
  train(b1, i1);
  train(b7, i7);
  train(b64, i64);
  for (int l = 0; l < 7; ++l) {
    const LaneResult &r7 = b7.results[static_cast<std::size_t>(l)], &r64 = b64.results[static_cast<std::size_t>(l)];
    EXPECT_EQ(r7.seed, r64.seed);
    EXPECT_EQ(r7.periodic_iterations, r64.periodic_iterations);
    EXPECT_EQ(r7.learning_hits, r64.learning_hits);
    EXPECT_EQ(r7.greedy_rate, r64.greedy_rate);  // bit-identical
    EXPECT_EQ(r7.sim_time, r64.sim_time);
  }
  EXPECT_EQ(b1.results[0].greedy_rate, b64.results[0].greedy_rate);
  EXPECT_EQ(b1.results[0].periodic_iterations, b64.results[0].periodic_iterations);
}

namespace {

// Every cache buffer's bytes, by name.
std::map<std::string, std::string> cache_bytes(const LearnerBatch& b) {
  std::map<std::string, std::string> out;
  b.for_each_buffer([&](const char* name, const auto& v, BufferRole role) {
    if (role == BufferRole::cache) out[name].assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
  });
  return out;
}

// x_I in the plane, three inputs: dx_I/dt = (u_1, u_2), u_3 drives nothing. Not flagged f_I = u
// (m != n_I), so its E(beta) comes from the sampled faces at set-up.
class ThreeInputPlane final : public HybridSystem {
 public:
  ThreeInputPlane() : HybridSystem(2, 1, 3, Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1)) {}
  std::string_view name() const override { return "three-input-plane"; }
  void flow(int lanes, int stride, const double* x, const double* u, const double*, double* dx) const override {
    for (int l = 0; l < lanes; ++l) {
      dx[l] = u[l];
      dx[stride + l] = u[stride + l];
      dx[2 * stride + l] = x[l] * u[stride + l] - x[stride + l] * u[l];
      dx[3 * stride + l] = dx[2 * stride + l];
    }
  }
};

}  // namespace

// After many Q writes and learning updates through set_q / learn_q, the incrementally kept caches
// equal a rebuild from scratch. Values from a small set, so ties of the argmax happen often.
TEST(LearnerBatch, QWritesKeepTheCachesEqualToAFullRebuild) {
  LearnerBatch b = testing::brockett_batch(3, 4, 32);
  std::mt19937 gen(12345);
  std::uniform_int_distribution<int> lane(0, 2), state(0, 4), ctl(0, 31), value(-2, 3), learn(0, 1);
  for (int i = 0; i < 20000; ++i) {
    const int l = lane(gen), s = state(gen), a = ctl(gen);
    const double v = 0.25 * value(gen);
    if (learn(gen)) b.learn_q(l, s, a, v);
    else b.set_q(l, s, a, v);
    if (i % 1000 != 999) continue;
    const auto kept = cache_bytes(b);
    for (int r = 0; r < 3; ++r) b.rebuild_caches(r);
    for (const auto& [name, bytes] : cache_bytes(b)) ASSERT_EQ(kept.at(name), bytes) << name << " after " << i + 1;
  }
  long updates = 0;
  for (int r = 0; r < 3; ++r)
    for (int pair = 0; pair < 5 * 32; ++pair) updates += b.q_count[b.pair_at(pair, r)];
  EXPECT_GT(updates, 9000);  // the learning updates ran, and reached the histories
}

// The E(beta) function reads controller a's inputs at rows a*m + j: with m = 3 != n_I = 2 it must
// agree with the set-up's E(beta) (a*n_I would read other controllers' inputs).
TEST(LearnerBatch, InwardControllersIndexControllersByInputCount) {
  LearningProblem p;
  p.system = std::make_shared<const ThreeInputPlane>();
  p.boundaries = BoundarySet::regular_polygon(4, Eigen::Vector2d::Zero(), 0.05, 1.0);
  p.boundaries.offsets.setConstant(0.5);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  p.controllers.inputs.resize(16, 3);
  for (int a = 0; a < 16; ++a) p.controllers.inputs.row(a) << unit(gen), unit(gen), 5.0 * unit(gen);
  p.initial_state = Eigen::Vector3d::Zero();
  const ValidSets want = validate_problem(p);
  LearnerBatch b({p}, {LearnerParams{}}, {1});
  std::uint64_t bits = 0;
  int differ = 0;
  for (int i = 0; i < 4; ++i) {
    inward_controllers(b, 0, i, &bits, 1);
    for (int a = 0; a < 16; ++a) {
      EXPECT_EQ(((bits >> a) & 1u) != 0, want.valid(i + 1, a)) << "face " << i + 1 << " controller " << a + 1;
      EXPECT_EQ(b.is_valid(0, i + 1, a), want.valid(i + 1, a));
      differ += want.valid(i + 1, a) != want.valid(i + 1, (a + 8) % 16);
    }
  }
  EXPECT_GT(differ, 0);  // the sets depend on which controller is read
}

// A failed lane's result keeps all it has done, the tuning's numbers included.
TEST(LearnerBatch, FailedLaneKeepsItsTuneFields) {
  LearnerBatch b = testing::brockett_batch(2, 4, 32);
  b.tune.trials[1] = 12;
  b.tune.accepted[1] = 5;
  b.tune.base[1] = 0.875;
  b.tune.start[1] = 4321;
  b.hits[1] = 5000;
  b.converged_at[1] = 300;
  b.fail_lane(1, "injected");
  const LaneResult& r = b.results[1];
  EXPECT_TRUE(r.failed());
  EXPECT_EQ(r.failure, "injected");
  EXPECT_EQ(r.tune_trials, 12);
  EXPECT_EQ(r.tune_accepted, 5);
  EXPECT_EQ(r.tune_rate, 0.875);
  EXPECT_EQ(r.tune_start, 4321);
  EXPECT_EQ(r.learning_hits, 5000);
  EXPECT_EQ(r.periodic_iterations, 300);
  EXPECT_TRUE(r.periodic);
  EXPECT_EQ(b.phase[1], LanePhase::failed);
  EXPECT_EQ(b.results[0].tune_start, -1);  // the other lane untouched
}

// assign_lane: every buffer of the copy equals the source's, but the lane's own random stream,
// group and work counters; the other lanes are untouched.
TEST(LearnerBatch, AssignLaneCopiesAllButTheLanesOwnStreamGroupAndWork) {
  LearnerBatch b = testing::brockett_batch(4, 4, 32);
  std::map<std::string, std::vector<double>> before;
  b.for_each_buffer([&](const std::string& name, auto& buf, BufferRole) {
    using T = typename std::decay_t<decltype(buf)>::value_type;
    for (std::size_t i = 0; i < buf.size(); ++i) buf[i] = static_cast<T>(static_cast<int>((i * 7 + name.size()) % 5));
    std::vector<double>& copy = before[name];  // (best_q has no rows without keep_best)
    for (const auto& v : buf) copy.push_back(static_cast<double>(v));
  });
  b.assign_lane(2, 1);
  const std::set<std::string> own{"rng", "group", "steps", "rhs_evals"};
  b.for_each_buffer([&](const std::string& name, const auto& buf, BufferRole) {
    const std::vector<double>& old = before.at(name);
    const std::size_t rows = b.rows_of(name, buf);
    auto at = [&](std::size_t r, int lane) {
      return LearnerBatch::is_lane_major(name) ? LearnerBatch::lane_at(r, lane, rows) : r * b.stride() + static_cast<std::size_t>(lane);
    };
    for (std::size_t r = 0; r < rows; ++r) {
      const double want = own.count(name) ? old[at(r, 2)] : old[at(r, 1)];
      EXPECT_EQ(static_cast<double>(buf[at(r, 2)]), want) << name << " row " << r;
      for (int l : {0, 1, 3}) EXPECT_EQ(static_cast<double>(buf[at(r, l)]), old[at(r, l)]) << name << " lane " << l;
    }
  });
}

// An exchange ranks the lanes by their reward rate since the last one: with replace_fraction 0.5
// of 4 lanes at rates 0.1, 0.4, 0.3, 0.2, lane 0 (worst) becomes lane 1 (best), lane 3 lane 2.
TEST(LearnerBatch, ExchangeCopiesTheBestIntoTheWorst) {
  for (const double fraction : {0.5, 0.25}) {
    LearnerParams p;
    p.lanes = 4;
    p.replace_fraction = fraction;
    LearnerBatch b = testing::brockett_batch(4, 4, 32, p);
    const int rr = b.system().reward_row();
    const double rates[4] = {0.1, 0.4, 0.3, 0.2};
    std::vector<std::uint64_t> rng0;
    for (int l = 0; l < 4; ++l) {
      b.t[static_cast<std::size_t>(l)] = 3.0;
      b.xchg_t0[static_cast<std::size_t>(l)] = 1.0;
      b.xchg_r0[static_cast<std::size_t>(l)] = 5.0;
      b.x[b.at(rr, l)] = 5.0 + 2.0 * rates[l];
      b.set_q(l, 0, 0, 10.0 + l);
      rng0.push_back(b.rng[b.at(0, l)]);
    }
    const std::vector<int> lanes{0, 1, 2, 3};
    exchange_lanes(b, lanes);
    const std::vector<double> want = fraction == 0.5 ? std::vector<double>{11, 11, 12, 12} : std::vector<double>{11, 11, 12, 13};
    for (int l = 0; l < 4; ++l) {
      EXPECT_EQ(b.q[b.pair_at(0, l)], want[static_cast<std::size_t>(l)]) << "lane " << l << ", fraction " << fraction;
      EXPECT_EQ(b.rng[b.at(0, l)], rng0[static_cast<std::size_t>(l)]) << "lane " << l;  // its own stream
      EXPECT_EQ(b.xchg_t0[static_cast<std::size_t>(l)], 3.0);  // the rates restart
    }
  }
}

TEST(LearnerBatch, ResultsIndependentOfBatchSizeAnalytic) { expect_batch_independent<AnalyticIntegrator>(); }
TEST(LearnerBatch, ResultsIndependentOfBatchSizeCvode) { expect_batch_independent<CvodeIntegrator>(); }

}  // namespace hybridlearn
