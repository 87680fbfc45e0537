#include "hybridlearn/systems/serpent.hpp"

#include <gtest/gtest.h>

#include "test_util.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/registry.hpp"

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

// ---- controller libraries ----------------------------------------------------------------------

constexpr SerpentLibrary kAllLibraries[] = {SerpentLibrary::random, SerpentLibrary::pairs, SerpentLibrary::wave,
                                            SerpentLibrary::sparse};

Eigen::MatrixXd library_controllers(SerpentLibrary lib, int N, int k, std::uint64_t seed) {
  SerpentSetup s = setup_for(N, k);
  s.library = lib;
  return make_serpent_problem(s, seed, serpent(N)).controllers.inputs;
}

int nonzeros(const Eigen::MatrixXd& u, int a) { return static_cast<int>((u.row(a).array() != 0.0).count()); }

TEST(Serpent, LibraryNamesRoundTrip) {
  for (SerpentLibrary l : kAllLibraries) EXPECT_EQ(parse_serpent_library(to_string(l)), l);
  EXPECT_EQ(to_string(SerpentLibrary::wave), "wave");
  EXPECT_EQ(SerpentSetup{}.library, SerpentLibrary::random);
  EXPECT_EQ(culprit_of([] { parse_serpent_library("foo"); }), "library");
}

// The default library is the paper's draw, redone here from the generator: k x N uniforms row by
// row, component j of controllers 2j / 2j+1 made positive / negative, then the 2N offsets.
TEST(Serpent, RandomLibraryIsThePaperDraw) {
  for (int N : {1, 3, 15})
    for (std::uint64_t seed : {0u, 1u, 77u}) {
      const int k = 21 * N;
      Rng r(seed, RngStream::instance);
      Eigen::MatrixXd u(k, N);
      for (int a = 0; a < k; ++a)
        for (int j = 0; j < N; ++j) u(a, j) = r.uniform(-1.0, 1.0);
      for (int j = 0; j < N; ++j) {
        u(2 * j, j) = std::abs(u(2 * j, j));
        u(2 * j + 1, j) = -std::abs(u(2 * j + 1, j));
      }
      const LearningProblem p = make_serpent_problem(setup_for(N, k), seed, serpent(N));
      EXPECT_EQ(p.controllers.inputs, u) << "N " << N << " seed " << seed;
      for (int i = 0; i < 2 * N; ++i)
        EXPECT_EQ(p.boundaries.offsets[i], std::max(p.boundaries.offset_min[i], r.uniform(0.0, std::numbers::pi / 2)));
      EXPECT_EQ(library_controllers(SerpentLibrary::random, N, k, seed), u);
    }
}

// initial_offset_max sets the initial offsets' range (pi: the draw before it was a key), and
// leaves the controllers as they are; a value outside (0, pi] is refused by name.
TEST(Serpent, InitialOffsetMaxScalesTheOffsetsDraw) {
  SerpentSetup wide = setup_for(15, 315);
  wide.initial_offset_max = std::numbers::pi;
  const LearningProblem a = make_serpent_problem(setup_for(15, 315), 9, serpent(15)), b = make_serpent_problem(wide, 9, serpent(15));
  EXPECT_EQ(a.controllers.inputs, b.controllers.inputs);
  for (int i = 0; i < 30; ++i) {
    EXPECT_LE(a.boundaries.offsets[i], std::max(a.boundaries.offset_min[i], std::numbers::pi / 2));
    if (b.boundaries.offsets[i] > b.boundaries.offset_min[i] && a.boundaries.offsets[i] > a.boundaries.offset_min[i])
      EXPECT_NEAR(b.boundaries.offsets[i], 2 * a.boundaries.offsets[i], 1e-12) << i;  // the same uniform draws, scaled
  }
  for (double bad : {0.0, 3.2, std::nan("")}) {
    SerpentSetup s = setup_for(15, 315);
    s.initial_offset_max = bad;
    EXPECT_EQ(testing::culprit_of([&] { make_serpent_problem(s, 9, serpent(15)); }), "initial_offset_max") << bad;
  }
}

// Every library: k rows of N components in [-1, 1], controller 2j inward at face -e_j (u_j > 0)
// and 2j+1 at +e_j (u_j < 0), so condition (3) holds and validate_problem accepts the problem.
TEST(Serpent, EveryLibraryHasAnInwardControllerAtEveryFace) {
  for (SerpentLibrary lib : kAllLibraries)
    for (int N : {2, 5, 15})
      for (int k : {2 * N, 2 * N + 1, 21 * N})
        for (std::uint64_t seed = 0; seed < 10; ++seed) {
          SerpentSetup s = setup_for(N, k);
          s.library = lib;
          const LearningProblem p = make_serpent_problem(s, seed, serpent(N));
          const Eigen::MatrixXd& u = p.controllers.inputs;
          const std::string where = std::string(to_string(lib)) + " N " + std::to_string(N) + " k " +
                                    std::to_string(k) + " seed " + std::to_string(seed);
          ASSERT_EQ(u.rows(), k) << where;
          ASSERT_EQ(u.cols(), N) << where;
          EXPECT_LE(u.cwiseAbs().maxCoeff(), 1.0) << where;
          for (int j = 0; j < N; ++j) {
            EXPECT_GT(u(2 * j, j), 0.0) << where << " joint " << j;
            EXPECT_LT(u(2 * j + 1, j), 0.0) << where << " joint " << j;
          }
          EXPECT_NO_THROW(validate_problem(p)) << where;
        }
}

TEST(Serpent, SparseControllersMoveOneJoint) {
  const Eigen::MatrixXd u = library_controllers(SerpentLibrary::sparse, 15, 315, 4);
  std::vector<int> used(15, 0);
  for (int a = 0; a < 315; ++a) {
    ASSERT_EQ(nonzeros(u, a), 1) << "controller " << a;
    Eigen::Index j = 0;
    EXPECT_GT(u.row(a).cwiseAbs().maxCoeff(&j), 0.0);
    if (a >= 30) ++used[static_cast<std::size_t>(j)];
  }
  for (int j = 0; j < 15; ++j) EXPECT_GT(used[static_cast<std::size_t>(j)], 0) << "free controllers skip joint " << j;
}

TEST(Serpent, PairControllersMoveTwoJointsAtOneSpeed) {
  for (int N : {2, 3, 15}) {
    const Eigen::MatrixXd u = library_controllers(SerpentLibrary::pairs, N, 21 * N, 5);
    bool mixed_signs = false;
    for (int a = 0; a < u.rows(); ++a) {
      ASSERT_EQ(nonzeros(u, a), 2) << "N " << N << " controller " << a;
      std::vector<double> v;
      for (int j = 0; j < N; ++j)
        if (u(a, j) != 0.0) v.push_back(u(a, j));
      EXPECT_EQ(std::abs(v[0]), std::abs(v[1])) << "N " << N << " controller " << a;
      mixed_signs |= v[0] * v[1] < 0.0;
    }
    EXPECT_TRUE(mixed_signs) << "N " << N;
  }
  EXPECT_EQ(culprit_of([] { library_controllers(SerpentLibrary::pairs, 1, 2, 1); }), "library");
}

// A sampled sine u_i = A sin(w i + phi) obeys u_{i+1} + u_{i-1} = 2 cos(w) u_i. Fit c = 2 cos w,
// check the recurrence, w = 2 pi / lambda in [pi / N, pi] and the implied amplitude A in (0, 1].
TEST(Serpent, WaveControllersAreSampledSines) {
  const int N = 15;
  const Eigen::MatrixXd u = library_controllers(SerpentLibrary::wave, N, 315, 6);
  int amplitudes_checked = 0;
  for (int a = 0; a < u.rows(); ++a) {
    double num = 0.0, den = 0.0;
    for (int i = 1; i + 1 < N; ++i) {
      num += (u(a, i + 1) + u(a, i - 1)) * u(a, i);
      den += u(a, i) * u(a, i);
    }
    const double c = num / den;
    for (int i = 1; i + 1 < N; ++i)
      ASSERT_NEAR(u(a, i + 1) + u(a, i - 1), c * u(a, i), 1e-9) << "controller " << a << " joint " << i;
    const double w = std::acos(std::clamp(c / 2.0, -1.0, 1.0));
    EXPECT_GE(w, std::numbers::pi / N - 1e-6) << "controller " << a;
    if (std::sin(w) < 0.2) continue;  // near lambda = 2 the amplitude is ill-conditioned
    const double quadrature = (u(a, 1) - u(a, 0) * std::cos(w)) / std::sin(w);
    const double A = std::hypot(u(a, 0), quadrature);
    EXPECT_GT(A, 0.0) << "controller " << a;
    EXPECT_LE(A, 1.0 + 1e-9) << "controller " << a;
    EXPECT_LE(u.row(a).cwiseAbs().maxCoeff(), A + 1e-9) << "controller " << a;
    ++amplitudes_checked;
  }
  EXPECT_GT(amplitudes_checked, 200);
}

TEST(Serpent, SeedDeterminesEveryLibrary) {
  for (SerpentLibrary lib : kAllLibraries) {
    const Eigen::MatrixXd a = library_controllers(lib, 6, 40, 42), b = library_controllers(lib, 6, 40, 42),
                          c = library_controllers(lib, 6, 40, 43);
    EXPECT_EQ(a, b) << to_string(lib);
    EXPECT_NE(a, c) << to_string(lib);
    if (lib != SerpentLibrary::random) {
      EXPECT_NE(a, library_controllers(SerpentLibrary::random, 6, 40, 42));
    }
  }
}

TEST(Serpent, LibraryKeyReachesTheProblem) {
  const auto& d = find_system("serpent");
  SystemCache cache;
  const SystemBuild b = d.build(SystemKeys(d, {{"links", std::int64_t{4}}, {"library", std::string("sparse")}}), cache);
  const LearningProblem p = b.make_problem(3);
  for (int a = 0; a < p.controllers.size(); ++a) EXPECT_EQ(nonzeros(p.controllers.inputs, a), 1);
  EXPECT_NE(b.summary.find("library=sparse"), std::string::npos) << b.summary;
  const SystemBuild r = d.build(SystemKeys(d, {{"links", std::int64_t{4}}}), cache);
  EXPECT_EQ(r.make_problem(3).controllers.inputs, library_controllers(SerpentLibrary::random, 4, 84, 3));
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
