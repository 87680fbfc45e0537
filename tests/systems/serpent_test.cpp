#include "hybridlearn/systems/serpent.hpp"

#include <gtest/gtest.h>

#include "test_util.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/core/error.hpp"
#include "hybridlearn/core/rng.hpp"

namespace hybridlearn {
namespace {

using testing::culprit_of;

using kernels::SerpentDrag;

std::shared_ptr<const SerpentSystem> serpent(int links, SerpentDrag d = SerpentDrag::componentwise) {
  return std::make_shared<const SerpentSystem>(links, d);
}

SerpentSetup setup_for(int links, int k) {
  SerpentSetup s;
  s.links = links;
  s.controllers = k;
  return s;
}


TEST(Serpent, Dimensions) {
  const SerpentSystem s(15);
  EXPECT_EQ(s.name(), "serpent");
  EXPECT_EQ(s.links(), 15);
  EXPECT_EQ(s.drag(), SerpentDrag::componentwise);
  EXPECT_EQ(s.n_internal(), 15);
  EXPECT_EQ(s.n_external(), 4);
  EXPECT_EQ(s.n_input(), 15);
  EXPECT_EQ(s.n_state(), 19);
  EXPECT_EQ(s.n_ode(), 20);
  EXPECT_EQ(s.reward_row(), 19);
  EXPECT_EQ(s.n_params(), 45);
  EXPECT_TRUE(s.internal_rate_is_input());
  EXPECT_FALSE(s.has_closed_form());
  EXPECT_TRUE(s.references().empty());
  for (int j = 0; j < 15; ++j) {
    EXPECT_EQ(s.lower()[j], -std::numbers::pi);
    EXPECT_EQ(s.upper()[j], std::numbers::pi);
  }
  EXPECT_EQ(SerpentSystem(3, SerpentDrag::prose).drag(), SerpentDrag::prose);
}

TEST(Serpent, NeedsALink) {
  EXPECT_EQ(culprit_of([] { SerpentSystem s(0); }), "links");
  EXPECT_EQ(culprit_of([] { SerpentSystem s(-3); }), "links");
}

TEST(Serpent, DragNamesRoundTrip) {
  for (SerpentDrag d : {SerpentDrag::componentwise, SerpentDrag::isotropic, SerpentDrag::prose, SerpentDrag::literal})
    EXPECT_EQ(parse_serpent_drag(to_string(d)), d);
  EXPECT_EQ(to_string(SerpentDrag::componentwise), "componentwise");
  EXPECT_EQ(culprit_of([] { parse_serpent_drag("quadratic"); }), "drag");
  EXPECT_EQ(culprit_of([] { parse_serpent_drag(""); }), "drag");
}

// The system's flow is the fast kernel.
TEST(Serpent, FlowIsTheKernel) {
  const int N = 5, lanes = 11, S = 16;
  const SerpentSystem s(N, SerpentDrag::isotropic);
  Rng r(9, RngStream::instance);
  std::vector<double> x(static_cast<std::size_t>((N + 5) * S)), u(static_cast<std::size_t>(N * S)),
      p(static_cast<std::size_t>(3 * N * S)), a(x.size()), b(x.size());
  for (auto& v : x) v = r.uniform(-1, 1);
  for (auto& v : u) v = r.uniform(-1, 1);
  for (auto& v : p) v = r.uniform(0.5, 1.5);
  s.flow(lanes, S, x.data(), u.data(), p.data(), a.data());
  kernels::serpent_flow(N, SerpentDrag::isotropic, lanes, S, x.data(), u.data(), p.data(), b.data());
  for (int row = 0; row < N + 5; ++row)
    for (int l = 0; l < lanes; ++l) EXPECT_EQ(a[static_cast<std::size_t>(row * S + l)], b[static_cast<std::size_t>(row * S + l)]);
}

TEST(Serpent, ProblemShape) {
  const auto sys = serpent(15);
  const LearningProblem p = make_serpent_problem(SerpentSetup{}, 1, sys);
  EXPECT_EQ(p.system, sys);
  EXPECT_EQ(p.boundaries.size(), 30);
  EXPECT_EQ(p.boundaries.dim(), 15);
  EXPECT_EQ(p.controllers.size(), 315);
  EXPECT_EQ(p.controllers.input_dim(), 15);
  ASSERT_EQ(p.initial_state.size(), 19);
  EXPECT_TRUE(p.initial_state.isZero(0.0));
  ASSERT_EQ(p.params.size(), 45);
  EXPECT_TRUE(p.params.isOnes(0.0));
  for (int j = 0; j < 15; ++j) {
    EXPECT_EQ(p.boundaries.normals(2 * j, j), 1.0);
    EXPECT_EQ(p.boundaries.normals(2 * j + 1, j), -1.0);
    EXPECT_EQ(p.boundaries.normals.row(2 * j).cwiseAbs().sum(), 1.0);
    EXPECT_EQ(p.boundaries.centre[j], 0.0);
  }
  for (int i = 0; i < 30; ++i) {
    EXPECT_NEAR(p.boundaries.offset_min[i], 0.05 * std::numbers::pi, 1e-15);
    EXPECT_EQ(p.boundaries.offset_max[i], std::numbers::pi);
    EXPECT_GE(p.boundaries.offsets[i], p.boundaries.offset_min[i]);
    EXPECT_LT(p.boundaries.offsets[i], std::numbers::pi);
  }
}

TEST(Serpent, ParamsAreLengthsMassesCoefficients) {
  SerpentSetup s = setup_for(3, 6);
  s.length = Eigen::Vector3d(1, 2, 3);
  s.mass = Eigen::Vector3d(4, 5, 6);
  s.drag_coeff = Eigen::Vector3d(0, 0.5, 7);
  const LearningProblem p = make_serpent_problem(s, 2, serpent(3));
  ASSERT_EQ(p.params.size(), 9);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(p.params[i], (std::vector<double>{1, 2, 3, 4, 5, 6, 0, 0.5, 7})[static_cast<std::size_t>(i)]);
}

// Every joint has a controller that raises it and one that lowers it, so every one of the 2N
// boundaries has a valid controller: condition (3), checked by validate_problem.
TEST(Serpent, ControllersCoverBothSignsOfEveryJoint) {
  for (int N : {1, 2, 5, 15})
    for (int k : {2 * N, 2 * N + 1, 21 * N})
      for (std::uint64_t seed = 0; seed < 25; ++seed) {
        const LearningProblem p = make_serpent_problem(setup_for(N, k), seed, serpent(N));
        for (int j = 0; j < N; ++j) {
          bool pos = false, neg = false;
          for (int a = 0; a < k; ++a) {
            const double v = p.controllers.inputs(a, j);
            ASSERT_GE(v, -1.0);
            ASSERT_LE(v, 1.0);
            pos |= v > 0.0;
            neg |= v < 0.0;
          }
          EXPECT_TRUE(pos && neg) << "N " << N << " k " << k << " seed " << seed << " joint " << j;
        }
        EXPECT_NO_THROW(validate_problem(p)) << "N " << N << " k " << k << " seed " << seed;
      }
}

TEST(Serpent, SeedDeterminesTheProblem) {
  const auto sys = serpent(5);
  const LearningProblem a = make_serpent_problem(setup_for(5, 20), 42, sys),
                        b = make_serpent_problem(setup_for(5, 20), 42, sys),
                        c = make_serpent_problem(setup_for(5, 20), 43, sys);
  EXPECT_EQ(a.controllers.inputs, b.controllers.inputs);
  EXPECT_EQ(a.boundaries.offsets, b.boundaries.offsets);
  EXPECT_NE(a.controllers.inputs, c.controllers.inputs);
  EXPECT_NE(a.boundaries.offsets, c.boundaries.offsets);
}

TEST(Serpent, FixedOffsetsSitAtTheBounds) {
  SerpentSetup s = setup_for(4, 8);
  s.random_offsets = false;
  const LearningProblem p = make_serpent_problem(s, 3, serpent(4));
  for (int i = 0; i < 8; ++i) EXPECT_EQ(p.boundaries.offsets[i], std::numbers::pi);
  EXPECT_NO_THROW(validate_problem(p));
  s.offset_min_fraction = 1.0;  // the boundaries pinned at the bounds
  s.random_offsets = true;
  const LearningProblem q = make_serpent_problem(s, 3, serpent(4));
  for (int i = 0; i < 8; ++i) EXPECT_EQ(q.boundaries.offsets[i], std::numbers::pi);
}

TEST(Serpent, BadSetupNamesTheCulprit) {
  const auto sys = serpent(5);
  auto make = [&](SerpentSetup s) { return [s, sys] { make_serpent_problem(s, 1, sys); }; };
  EXPECT_EQ(culprit_of(make(setup_for(5, 9))), "controllers");
  EXPECT_EQ(culprit_of(make(setup_for(4, 20))), "links");  // does not match the system
  EXPECT_EQ(culprit_of(make(setup_for(0, 20))), "links");
  EXPECT_EQ(culprit_of([] { make_serpent_problem(setup_for(5, 20), 1, nullptr); }), "system");
  for (double f : {0.0, -0.1, 1.5, std::nan("")}) {
    SerpentSetup s = setup_for(5, 20);
    s.offset_min_fraction = f;
    EXPECT_EQ(culprit_of(make(s)), "offset_min_fraction") << f;
  }
  const Eigen::VectorXd ok = Eigen::VectorXd::Ones(5);
  auto with = [&](int field, Eigen::VectorXd v) {
    SerpentSetup s = setup_for(5, 20);
    (field == 0 ? s.length : field == 1 ? s.mass : s.drag_coeff) = std::move(v);
    return make(s);
  };
  const char* names[] = {"length", "mass", "drag_coeff"};
  for (int field = 0; field < 3; ++field) {
    Eigen::VectorXd v = ok;
    EXPECT_EQ(culprit_of(with(field, Eigen::VectorXd::Ones(4))), names[field]);  // wrong size
    v[2] = std::nan("");
    EXPECT_EQ(culprit_of(with(field, v)), names[field]);
    v[2] = std::numeric_limits<double>::infinity();
    EXPECT_EQ(culprit_of(with(field, v)), names[field]);
    v[2] = -0.5;
    EXPECT_EQ(culprit_of(with(field, v)), names[field]);
    v[2] = 0.0;  // a link without a fin is allowed; without length or mass it is not
    if (field == 2)
      EXPECT_NO_THROW(with(field, v)());
    else
      EXPECT_EQ(culprit_of(with(field, v)), names[field]);
  }
}

// A batch of 5-link learners builds (validate_problem, E(beta) per lane) and its flow runs.
TEST(Serpent, FiveLinkLearnersMakeABatch) {
  const auto sys = serpent(5);
  std::vector<LearningProblem> probs;
  std::vector<LearnerParams> params;
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < 3; ++i) {
    seeds.push_back(derive_seed(7, static_cast<std::uint64_t>(i)));
    probs.push_back(make_serpent_problem(setup_for(5, 40), seeds.back(), sys));
    params.push_back(LearnerParams{});
  }
  LearnerBatch b(probs, params, seeds);
  EXPECT_EQ(b.lanes(), 3);
  EXPECT_EQ(b.shape().n_internal, 5);
  EXPECT_EQ(b.shape().n_external, 4);
  EXPECT_EQ(b.shape().n_params, 15);
  EXPECT_EQ(b.shape().eta, 10);
  EXPECT_EQ(b.shape().k, 40);
  std::vector<double> dx(b.x.size(), 0.0);
  for (int l = 0; l < 3; ++l)
    for (int j = 0; j < 5; ++j) b.u[b.at(j, l)] = 0.5;  // curl every joint
  b.system().flow(b.lanes(), b.stride(), b.x.data(), b.u.data(), b.sys_params.data(), dx.data());
  for (int l = 0; l < 3; ++l) {
    for (int row = 0; row < 10; ++row) EXPECT_TRUE(std::isfinite(dx[b.at(row, l)]));
    EXPECT_GT(dx[b.at(8, l)], 0.0);  // straight body curling up pushes the head sideways (+y)
  }
}

}  // namespace
}  // namespace hybridlearn
