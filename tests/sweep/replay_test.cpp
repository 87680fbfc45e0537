// Replay through the registry (sweep/replay.hpp): simulate reads everything it needs from the
// system's descriptor, so a system registered at run time with a replay is simulated like the
// built-in ones, and what a system cannot replay, or does not take, is refused by name.
#include <gtest/gtest.h>

#include <cmath>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/replay.hpp"

namespace hl = hybridlearn;

namespace {
hl::ReplaySetup brockett_setup(const std::string& system) {
  hl::ReplaySetup s;
  s.system = system;
  s.integrator = {"analytic", 1e-10, 1e-12};
  s.controls = {{1.0, 0.5}, {0.0, -1.0}};
  return s;
}

std::string culprit_of(const hl::ReplaySetup& s) {
  try {
    hl::replay_controls(s);
  } catch (const hl::ValidationError& e) {
    return e.culprit() + ": " + e.reason();
  }
  return "no error";
}
}  // namespace

// Brockett from the origin: u = (1, 0.5) reaches x1 = 1 at t = 1, x = (1, 0.5), and x_E stays 0
// (x1 u2 - x2 u1 = 0 on a ray from the origin); then u = (0, -1) reaches x2 = -1 at t = 2.5 with
// x_E = integral of x1 u2 - x2 u1 = -1.5 (x1 = 1 throughout).
TEST(Replay, BrockettMatchesTheClosedFormWithItsDescriptorsColumns) {
  const hl::SegmentEnds e = hl::replay_controls(brockett_setup("brockett"));
  ASSERT_TRUE(e.failure.empty()) << e.failure;
  ASSERT_EQ(e.t.size(), 3u);
  EXPECT_NEAR(e.t[1], 1.0, 1e-12);
  EXPECT_NEAR(e.t[2], 2.5, 1e-12);
  EXPECT_NEAR(e.x[3 + 0], 1.0, 1e-12);
  EXPECT_NEAR(e.x[3 + 1], 0.5, 1e-12);
  EXPECT_NEAR(e.x[3 + 2], 0.0, 1e-12);
  EXPECT_NEAR(e.x[6 + 1], -1.0, 1e-12);
  EXPECT_NEAR(e.x[6 + 2], -1.5, 1e-12);
  EXPECT_EQ(e.first_row, 0);
  EXPECT_EQ(e.columns, (std::vector<std::string>{"x_I1", "x_I2", "x_E"}));
}

TEST(Replay, ASystemRegisteredAtRunTimeReplaysThroughItsDescriptor) {
  hl::SystemDescriptor d = hl::find_system("brockett");
  d.name = "brockett-replayer";
  d.replay.prints_internal = false;
  d.replay.columns = {"area"};
  hl::register_system(d, /*replace=*/true);
  const hl::SegmentEnds a = hl::replay_controls(brockett_setup("brockett"));
  const hl::SegmentEnds b = hl::replay_controls(brockett_setup("brockett-replayer"));
  EXPECT_EQ(a.t, b.t);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(b.first_row, 2);  // x_E's row
  EXPECT_EQ(b.columns, std::vector<std::string>{"area"});
  const std::vector<std::string> names = hl::replay_systems();
  EXPECT_NE(std::find(names.begin(), names.end(), "brockett-replayer"), names.end());
}

TEST(Replay, RefusesWhatTheDescriptorDoesNotOffer) {
  EXPECT_EQ(culprit_of(brockett_setup("scooter")).rfind("system: simulate cannot replay controls on 'scooter' (it can on: brockett, serpent", 0), 0u)
      << culprit_of(brockett_setup("scooter"));
  hl::ReplaySetup s = brockett_setup("brockett");
  s.keys["links"] = std::int64_t{3};
  EXPECT_EQ(culprit_of(s), "links: not a key simulate takes for system 'brockett' (it takes: none)");
  s = brockett_setup("brockett");
  s.lists["mass"] = {1.0};
  EXPECT_EQ(culprit_of(s), "mass: not a list simulate takes for system 'brockett' (it takes: none)");
  hl::ReplaySetup serpent;
  serpent.keys["links"] = std::int64_t{2};
  serpent.lists["length"] = {1.0, 1.0, 1.0};
  serpent.controls = {{1.0, 0.5}};
  EXPECT_EQ(culprit_of(serpent), "length: needs 1 or N = 2 values, got 3");
  serpent.lists.clear();
  serpent.keys["library"] = std::string("wave");  // a serpent key, but not one that shapes the replay
  EXPECT_EQ(culprit_of(serpent).rfind("library: not a key simulate takes for system 'serpent' (it takes: links, drag)", 0), 0u);
  serpent.keys.erase("library");
  serpent.keys["links"] = std::int64_t{0};
  EXPECT_EQ(culprit_of(serpent).rfind("links:", 0), 0u) << culprit_of(serpent);
}
