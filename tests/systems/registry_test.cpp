// The system registry: every descriptor builds from its defaults, its keys' defaults pass their
// own checks, bad keys are refused by name, and a user's system can be registered.
#include <gtest/gtest.h>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/systems/brockett.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hl = hybridlearn;

TEST(Registry, EverySystemBuildsFromItsDefaults) {
  ASSERT_GE(hl::system_registry().size(), 3u);
  for (const auto& d : hl::system_registry()) {
    for (const auto& k : d.keys) {
      if (!k.default_value) continue;
      EXPECT_NO_THROW(hl::check_value(k, *k.default_value)) << d.name << "." << k.name;
    }
    hl::SystemCache cache;
    const hl::SystemBuild b = d.build(hl::SystemKeys(d, {}), cache);
    ASSERT_TRUE(b.system) << d.name;
    const hl::LearningProblem p = b.make_problem(1);
    EXPECT_NO_THROW(hl::validate_problem(p)) << d.name;
    EXPECT_FALSE(b.shape_key.empty());
    EXPECT_FALSE(b.summary.empty());
    // Equal keys share one system object (learners can then share a batch).
    EXPECT_EQ(d.build(hl::SystemKeys(d, {}), cache).system, b.system) << d.name;
  }
}

TEST(Registry, RefusesUnknownSystemsAndKeysByName) {
  try {
    hl::find_system("snake");
    FAIL();
  } catch (const hl::ValidationError& e) {
    EXPECT_EQ(e.culprit(), "name");
    EXPECT_NE(e.reason().find("available: brockett, serpent, scooter"), std::string::npos) << e.reason();
  }
  const auto& brockett = hl::find_system("brockett");
  try {
    hl::SystemKeys(brockett, {{"links", std::int64_t{5}}});
    FAIL();
  } catch (const hl::ValidationError& e) {
    EXPECT_EQ(e.culprit(), "links");
  }
  EXPECT_THROW(hl::SystemKeys(hl::find_system("scooter"), {{"direction", std::string("up")}}), hl::ValidationError);
  EXPECT_THROW(hl::SystemKeys(hl::find_system("serpent"), {{"mass", 0.0}}), hl::ValidationError);
}

TEST(Registry, UserSystemsRegisterOnce) {
  hl::SystemDescriptor d = hl::find_system("brockett");
  d.name = "brockett-copy";
  hl::register_system(d);
  EXPECT_EQ(&hl::find_system("brockett-copy"), &hl::system_registry().back());
  EXPECT_THROW(hl::register_system(d), hl::ValidationError);  // taken
  d.name = "";
  EXPECT_THROW(hl::register_system(d), hl::ValidationError);
}

TEST(Registry, ReplaceSwapsAnAddedSystemInPlaceButNeverABuiltInOne) {
  hl::SystemDescriptor d = hl::find_system("brockett");
  d.name = "brockett-replaced";
  hl::register_system(d);
  const std::size_t size = hl::system_registry().size();
  const hl::SystemDescriptor* slot = &hl::find_system("brockett-replaced");
  d.doc = "second";
  hl::register_system(d, /*replace=*/true);
  EXPECT_EQ(hl::system_registry().size(), size);
  EXPECT_EQ(&hl::find_system("brockett-replaced"), slot);
  EXPECT_EQ(slot->doc, "second");
  d.name = "serpent";
  try {
    hl::register_system(d, /*replace=*/true);
    ADD_FAILURE() << "a built-in system was replaced";
  } catch (const hl::ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("built in"), std::string::npos) << e.what();
  }
  EXPECT_NE(hl::find_system("serpent").doc, "second");
}

TEST(Registry, SerpentControllersDefaultTo21PerLink) {
  const auto& d = hl::find_system("serpent");
  hl::SystemCache cache;
  const hl::SystemBuild b = d.build(hl::SystemKeys(d, {{"links", std::int64_t{4}}}), cache);
  EXPECT_EQ(b.make_problem(1).controllers.size(), 84);
  EXPECT_EQ(b.learner_defaults(hl::LearnerParams{}).max_hits, 200000);
}
