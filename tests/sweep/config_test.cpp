// The sweep configuration: grids expand in order, learners index as point * trials + trial, and
// every bad input throws a ConfigError naming FILE:LINE: key.
#include "hybridlearn/sweep/config.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/sweep/runner.hpp"

namespace hybridlearn {
namespace {

const char* kBase = R"(name = "t"
seed = 3
trials = 2
[system]
name = "brockett"
[learner]
max_hits = 100
)";

TEST(SweepConfig, GridIsACartesianProductFirstAxisSlowest) {
  const SweepConfig c = parse_sweep_config_text(std::string(kBase) + R"(
[grid]
"learner.alpha" = [0.5, 0.75]
shape = [{"system.boundaries" = 4, "system.controllers" = 32}, {"system.boundaries" = 8, "system.controllers" = 64},
         {"system.boundaries" = 6, "system.controllers" = 16}]
)", "g.toml");
  ASSERT_EQ(c.points.size(), 6u);
  EXPECT_EQ(c.learner_count(), 12);
  ASSERT_EQ(c.coord_names, (std::vector<std::string>{"learner.alpha", "system.boundaries", "system.controllers"}));
  EXPECT_EQ(c.points[0].coords, (std::vector<std::string>{"0.5", "4", "32"}));
  EXPECT_EQ(c.points[2].coords, (std::vector<std::string>{"0.5", "6", "16"}));
  EXPECT_EQ(c.points[3].coords, (std::vector<std::string>{"0.75", "4", "32"}));
  EXPECT_DOUBLE_EQ(c.points[3].params.alpha, 0.75);
  EXPECT_EQ(c.points[4].params.max_hits, 100);
  EXPECT_EQ(c.point_of(7), 3);
  EXPECT_EQ(c.trial_of(7), 1);
  // Per-trial seeds: the same trial sees the same problem at every grid point.
  EXPECT_EQ(c.seed_of(1), derive_seed(3, 1));
  EXPECT_EQ(c.seed_of(7), derive_seed(3, 1));
  // Equal systems are one object (a batch needs that); shapes differ by eta and k.
  EXPECT_EQ(c.points[0].system.get(), c.points[1].system.get());
  EXPECT_NE(c.points[0].shape_key, c.points[1].shape_key);
  EXPECT_EQ(c.points[0].shape_key, c.points[3].shape_key);
}

TEST(SweepConfig, AxesFollowTheFileNotTheKeyOrder) {
  const SweepConfig c = parse_sweep_config_text(std::string(kBase) + R"(
[grid]
"system.boundaries" = [4, 8]
"learner.alpha" = [0.5, 0.75, 1.0]
pair = [{"learner.gamma" = 0.1, "learner.c" = 0.2}]
)", "o.toml");
  ASSERT_EQ(c.coord_names, (std::vector<std::string>{"system.boundaries", "learner.alpha", "learner.gamma", "learner.c"}));
  EXPECT_EQ(c.points[1].coords, (std::vector<std::string>{"4", "0.75", "0.10000000000000001", "0.20000000000000001"}));
  EXPECT_EQ(c.points[3].coords[0], "8");
}

TEST(SweepConfig, PerLearnerSeedsAndDefaults) {
  const SweepConfig c = parse_sweep_config_text("seeds = \"per-learner\"\ntrials = 4\n[system]\nname = \"serpent\"\nlinks = 3\n", "s.toml");
  EXPECT_EQ(c.seed_of(3), derive_seed(1, 3));
  ASSERT_EQ(c.points.size(), 1u);
  EXPECT_EQ(c.points[0].integrator.name, "dopri");
  EXPECT_EQ(c.points[0].params.reward, RewardKind::segment_integral);  // the serpent's defaults
  EXPECT_DOUBLE_EQ(c.points[0].params.corner_eps, 0.1);
  EXPECT_EQ(c.batch, 8);
}

TEST(SweepConfig, AlphaDecayIsALearnerKeyAndAGridAxis) {
  const SweepConfig c = parse_sweep_config_text(std::string(kBase) + "alpha_decay = 3\n[grid]\n\"learner.alpha_decay\" = [0, 2.5]\n",
                                                "d.toml");
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_EQ(c.points[0].params.alpha_decay, 0.0);
  EXPECT_EQ(c.points[1].params.alpha_decay, 2.5);
  EXPECT_EQ(parse_sweep_config_text(std::string(kBase) + "alpha_decay = 3\n", "d.toml").points[0].params.alpha_decay, 3.0);
  EXPECT_EQ(parse_sweep_config_text(kBase, "d.toml").points[0].params.alpha_decay, 0.0);  // default: constant alpha
}

TEST(SweepConfig, HashIgnoresBatchAndOutputButNotParameters) {
  const std::string a = std::string(kBase);
  const SweepConfig c1 = parse_sweep_config_text(a, "a.toml");
  const SweepConfig c2 = parse_sweep_config_text(a + "[output]\ntraces = [1]\n", "b.toml");
  const SweepConfig c3 = parse_sweep_config_text("batch = 3\n" + a, "c.toml");
  const SweepConfig c4 = parse_sweep_config_text(a + "alpha = 0.5\n", "d.toml");
  EXPECT_EQ(c1.config_hash, c2.config_hash);
  EXPECT_EQ(c1.config_hash, c3.config_hash);
  EXPECT_NE(c1.config_hash, c4.config_hash);
  EXPECT_EQ(c1.config_hash.size(), 16u);
}

// The hash covers every resolved value, not only the keys written: a default stated explicitly
// hashes as the default left out (so does a system default), and the canonical configuration
// names keys the file never wrote, so a build whose defaults differ refuses to resume the sweep.
TEST(SweepConfig, HashCoversTheResolvedValuesNotTheWrittenKeys) {
  const std::string a = std::string(kBase);
  const SweepConfig c1 = parse_sweep_config_text(a, "a.toml");
  const SweepConfig c2 = parse_sweep_config_text(a + "alpha = 0.75\n[search]\npopulation = 256\n", "b.toml");
  EXPECT_EQ(c1.config_hash, c2.config_hash);
  const nlohmann::json j = nlohmann::json::parse(c1.canonical_json);
  for (const char* path : {"learner.alpha", "learner.sigma_inf2", "integrator.name", "search.population"})
    EXPECT_TRUE(j.at("points").at(0).contains(path)) << path;
  const std::string serpent = "[system]\nname = \"serpent\"\nlinks = 3\n";
  const SweepConfig s1 = parse_sweep_config_text(serpent, "s1.toml");
  const SweepConfig s2 = parse_sweep_config_text(serpent + "initial_offset_max = 1.5707963267948966\n", "s2.toml");
  const SweepConfig s3 = parse_sweep_config_text(serpent + "initial_offset_max = 3.0\n", "s3.toml");
  EXPECT_EQ(s1.config_hash, s2.config_hash);
  EXPECT_NE(s1.config_hash, s3.config_hash);
}

struct BadConfig {
  const char* what;
  std::string text;
  std::string message;  // must appear in what()
};

void PrintTo(const BadConfig& b, std::ostream* os) { *os << b.what; }

class SweepConfigRejects : public testing::TestWithParam<BadConfig> {};

TEST_P(SweepConfigRejects, NamingFileLineAndKey) {
  try {
    parse_sweep_config_text(GetParam().text, "bad.toml");
    FAIL() << "accepted: " << GetParam().what;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().message), std::string::npos)
        << GetParam().what << ": got '" << e.what() << "'";
  }
}

const std::string B = kBase;  // lines 1-7; keys appended below start at line 8
INSTANTIATE_TEST_SUITE_P(
    Table, SweepConfigRejects,
    testing::Values(
        BadConfig{"toml syntax", B + "alpha = = 1\n", "bad.toml:8"},
        BadConfig{"unknown root key", "seeed = 1\n" + B, "bad.toml:1: seeed: unknown key"},
        BadConfig{"unknown table", B + "[sytem]\nname = 1\n", "bad.toml:8: sytem: unknown table"},
        BadConfig{"unknown learner key", B + "alhpa = 0.5\n", "bad.toml:8: learner.alhpa: unknown key"},
        BadConfig{"wrong type", B + "alpha = \"big\"\n", "bad.toml:8: learner.alpha: expected a number, got a string"},
        BadConfig{"integer expected", B + "eval_hits = 1.5\n", "learner.eval_hits: expected an integer"},
        BadConfig{"nan alpha", B + "alpha = nan\n", "bad.toml:8: learner.alpha: must be in (0, 1]"},
        BadConfig{"inf gamma", B + "gamma = inf\n", "bad.toml:8: learner.gamma: must be in [0, 1)"},
        BadConfig{"negative c", B + "c = -1.0\n", "learner.c: must be finite and >= 0"},
        BadConfig{"zero delta_p", B + "delta_p = 0\n", "learner.delta_p: must be finite and > 0"},
        BadConfig{"negative alpha_decay", B + "alpha_decay = -2\n", "bad.toml:8: learner.alpha_decay: must be finite and >= 0"},
        BadConfig{"window too small", B + "sigma_n2 = 1\n", "learner.sigma_n2"},
        BadConfig{"eval_hits zero", B + "eval_hits = 0\n", "learner.eval_hits: must be >= 1"},
        BadConfig{"max_hits huge", B + "converge_window = 99999999999\n", "learner.converge_window: must be >= 2, got 99999999999"},
        BadConfig{"unknown mode", B + "mode = \"greedy\"\n", "bad.toml:8: learner.mode: unknown value 'greedy' (expected value, literal, oriented, adaptive, steady)"},
        BadConfig{"unknown exploration", B + "exploration = \"x\"\n", "learner.exploration: unknown value 'x' (expected value, per-pair)"},
        BadConfig{"unknown reward", B + "reward = \"x\"\n", "learner.reward: unknown value 'x' (expected mean, integral, excess)"},
        BadConfig{"missing system", "trials = 1\n", "bad.toml: system.name: missing"},
        BadConfig{"unknown system", "[system]\nname = \"snake\"\n", "bad.toml:2: system.name: unknown system 'snake'"},
        BadConfig{"key of another system", "[system]\nname = \"brockett\"\nlinks = 5\n",
                  "bad.toml:3: system.links: unknown key for system 'brockett'"},
        BadConfig{"eta too small", "[system]\nname = \"brockett\"\nboundaries = 2\n",
                  "bad.toml:3: system.boundaries: must be >= 3, got 2"},
        BadConfig{"k not a multiple of 8", "[system]\nname = \"brockett\"\ncontrollers = 30\n",
                  "bad.toml:3: system.controllers: k must be a positive multiple of 8"},
        BadConfig{"serpent k < 2N", "[system]\nname = \"serpent\"\nlinks = 5\ncontrollers = 9\n",
                  "bad.toml:4: system.controllers: k must be at least 2 N = 10"},
        BadConfig{"serpent zero links", "[system]\nname = \"serpent\"\nlinks = 0\n", "bad.toml:3: system.links"},
        BadConfig{"serpent negative mass", "[system]\nname = \"serpent\"\nlinks = 3\nmass = -1.0\n", "system.mass"},
        BadConfig{"serpent unknown drag", "[system]\nname = \"serpent\"\nlinks = 3\ndrag = \"wet\"\n",
                  "bad.toml:4: system.drag: unknown value 'wet' (expected componentwise, isotropic, prose, literal)"},
        BadConfig{"serpent unknown library", "[system]\nname = \"serpent\"\nlinks = 3\nlibrary = \"foo\"\n",
                  "bad.toml:4: system.library: unknown value 'foo' (expected random, pairs, wave, sparse)"},
        BadConfig{"serpent wave is refused", "[system]\nname = \"serpent\"\nlinks = 3\nlibrary = \"wave\"\n",
                  "bad.toml:4: system.library: 'wave' cannot be learned: every wave controller moves all joints at once"},
        BadConfig{"analytic on serpent", "[system]\nname = \"serpent\"\nlinks = 3\n[integrator]\nname = \"analytic\"\n",
                  "bad.toml:5: integrator.name: the analytic integrator needs a closed-form flow; system 'serpent' has none"},
        BadConfig{"unknown integrator", B + "[integrator]\nname = \"euler\"\n", "bad.toml:9: integrator.name: unknown value 'euler' (expected analytic, dopri, cvode)"},
        BadConfig{"negative rtol", B + "[integrator]\nname = \"cvode\"\nrtol = -1e-6\n", "bad.toml:10: integrator.rtol: must be finite and > 0"},
        BadConfig{"trials zero", "trials = 0\n[system]\nname = \"brockett\"\n", "bad.toml:1: trials: must be in [1, 10000000]"},
        BadConfig{"negative seed", "seed = -4\n[system]\nname = \"brockett\"\n", "bad.toml:1: seed: must be >= 0"},
        BadConfig{"batch zero", "batch = 0\n[system]\nname = \"brockett\"\n", "bad.toml:1: batch: must be in [1, 4096]"},
        BadConfig{"unknown seeds scheme", "seeds = \"random\"\n[system]\nname = \"brockett\"\n", "bad.toml:1: seeds: unknown value 'random' (expected per-trial, per-learner)"},
        BadConfig{"system not a table", "system = \"brockett\"\n", "bad.toml:1: system: expected a table"},
        BadConfig{"empty grid axis", B + "[grid]\n\"learner.alpha\" = []\n", "bad.toml:9: grid.learner.alpha: expected a non-empty array"},
        BadConfig{"grid axis not an array", B + "[grid]\n\"learner.alpha\" = 0.5\n", "grid.learner.alpha: expected a non-empty array"},
        BadConfig{"grid unknown key", B + "[grid]\n\"learner.alfa\" = [0.5]\n", "bad.toml:9: learner.alfa: unknown learner key"},
        BadConfig{"grid bare key", B + "[grid]\nalpha = [0.5]\n", "bad.toml:9: alpha: a grid key must be 'section.key'"},
        BadConfig{"grid bad value", B + "[grid]\n\"learner.alpha\" = [0.5, 2.0]\n", "bad.toml:9: learner.alpha: must be in (0, 1]"},
        BadConfig{"grid wrong type", B + "[grid]\n\"system.boundaries\" = [4, \"eight\"]\n",
                  "bad.toml:9: system.boundaries: expected an integer, got a string"},
        BadConfig{"grid bad table value", B + "[grid]\nshape = [{\"system.boundaries\" = 4}, {\"system.controllers\" = 12}]\n",
                  "bad.toml:9: system.controllers: k must be a positive multiple of 8"},
        BadConfig{"grid empty table", B + "[grid]\nshape = [{}]\n", "grid.shape: empty table"},
        BadConfig{"trace index out of range", B + "[output]\ntraces = [2]\n", "output.traces: learner 2 does not exist"},
        BadConfig{"trace negative", B + "[output]\ntraces = [-1]\n", "bad.toml:9: output.traces: learner index must be >= 0"},
        BadConfig{"output unknown key", B + "[output]\nplots = true\n", "bad.toml:9: output.plots: unknown key"},
        BadConfig{"unknown search key", B + "[search]\npopulaton = 8\n", "bad.toml:9: search.populaton: unknown key"},
        BadConfig{"search population too small", B + "[search]\npopulation = 1\n",
                  "bad.toml:9: search.population: must be in [2, 1048576], got 1"},
        BadConfig{"search ceiling not bool", B + "[search]\nceiling = 1\n", "bad.toml:9: search.ceiling: expected true or false"},
        BadConfig{"grid unknown search key", B + "[grid]\n\"search.generation\" = [1]\n",
                  "bad.toml:9: search.generation: unknown search key"},
        BadConfig{"orientation on the serpent", "[system]\nname = \"serpent\"\nlinks = 3\n[learner]\nmode = \"oriented\"\n",
                  "learner.learn_orientation: needs a planar x_I"},
        BadConfig{"tune flag not bool", B + "learn_controllers = 1\n", "bad.toml:8: learner.learn_controllers: expected true or false"},
        BadConfig{"wall_time not bool", B + "[output]\nwall_time = 1\n", "output.wall_time: expected true or false"}));

TEST(SweepConfig, MissingFileIsNamed) {
  try {
    parse_sweep_config("/nonexistent/sweep.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/sweep.toml: cannot read"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hybridlearn

namespace hybridlearn {

// A build learners cannot run on (the serpent's wave library) still resolves, so that search can
// take it; train, sweeps and run_learners refuse it by its key before any learner starts.
TEST(SweepConfig, WaveResolvesForSearchButLearnersRefuseIt) {
  Settings s;
  s["system.name"] = Setting{std::string("serpent"), 0};
  s["system.links"] = Setting{std::int64_t{3}, 0};
  s["system.library"] = Setting{std::string("wave"), 0};
  const SweepConfig c = single_point_sweep(s, 1, 1, SeedScheme::per_trial, 8);
  ASSERT_EQ(c.points.size(), 1u);
  EXPECT_EQ(c.points[0].not_learnable_key, "system.library");
  EXPECT_NE(c.points[0].make_problem(1).controllers.inputs.size(), 0);
  try {
    run_learners(c, {0}, RunOptions{}, [](int, const std::string&, const LaneResult&) { FAIL() << "a learner ran"; });
    FAIL() << "run_learners took a wave serpent";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "system.library");
    EXPECT_NE(e.reason().find("Zeno trap"), std::string::npos) << e.reason();
  }
  s["system.library"] = Setting{std::string("random"), 0};
  EXPECT_NO_THROW(check_learnable(single_point_sweep(s, 1, 1, SeedScheme::per_trial, 8)));
}

}  // namespace hybridlearn
