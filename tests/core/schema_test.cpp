// The parameter schema: ranges, parsing, flag spellings, and the learner key table against
// LearnerParams (the table's documented defaults must be the struct's).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/schema.hpp"
#include "test_util.hpp"

namespace hl = hybridlearn;

namespace {
// A value just outside a key's range, or NAN when the key has no bound to cross.
double outside(const hl::KeySpec& k) {
  if (std::isfinite(k.lo)) return k.type == hl::KeyType::integer ? k.lo - 1 : (k.lo_open ? k.lo : k.lo - 1);
  if (std::isfinite(k.hi)) return k.type == hl::KeyType::integer ? k.hi + 1 : (k.hi_open ? k.hi : k.hi + 1);
  return NAN;
}
hl::KeyValue value_of(const hl::KeySpec& k, double v) {
  if (k.type == hl::KeyType::integer) return static_cast<std::int64_t>(v);
  return v;
}
}  // namespace

TEST(Schema, RangeTextAndChecks) {
  const hl::KeySpec alpha = hl::key_real("alpha", 0.75, "", 0, 1, true, false);
  EXPECT_EQ(hl::range_text(alpha), "must be in (0, 1]");
  EXPECT_NO_THROW(hl::check_value(alpha, hl::KeyValue{1.0}));
  EXPECT_NO_THROW(hl::check_value(alpha, hl::KeyValue{std::int64_t{1}}));  // an integer is a number
  for (double bad : {0.0, 1.5, double(NAN), double(INFINITY)}) {
    try {
      hl::check_value(alpha, hl::KeyValue{bad});
      ADD_FAILURE() << "accepted " << bad;
    } catch (const hl::ValidationError& e) {
      EXPECT_EQ(e.culprit(), "alpha");
      EXPECT_NE(e.reason().find("must be in (0, 1]"), std::string::npos) << e.reason();
    }
  }
  const hl::KeySpec n = hl::key_integer("trials", 1, "", 1, 10);
  EXPECT_EQ(hl::range_text(n), "must be in [1, 10]");
  EXPECT_THROW(hl::check_value(n, hl::KeyValue{2.0}), hl::ValidationError);  // a real is not an integer
  EXPECT_THROW(hl::check_value(n, hl::KeyValue{std::int64_t{0}}), hl::ValidationError);
}

TEST(Schema, ParsesCommandLineWords) {
  const hl::KeySpec n = hl::key_integer("max_hits", 1, "", 1);
  EXPECT_EQ(hl::as_integer(hl::parse_value(n, "250")), 250);
  for (const char* bad : {"", "2.5", "12abc", "99999999999999999999", "0"}) EXPECT_THROW(hl::parse_value(n, bad), hl::ValidationError) << bad;
  const hl::KeySpec b = hl::key_bool("tune_offsets", false, "");
  EXPECT_TRUE(hl::as_bool(hl::parse_value(b, "true")));
  EXPECT_THROW(hl::parse_value(b, "yes"), hl::ValidationError);
  const hl::KeySpec c = hl::key_choice("reward", {"mean", "integral"}, "mean", "");
  EXPECT_EQ(hl::as_choice(hl::parse_value(c, "integral")), "integral");
  EXPECT_THROW(hl::parse_value(c, "max"), hl::ValidationError);
}

TEST(Schema, OneFlagSpellingPerKey) {
  EXPECT_EQ(hl::flag_of("learner", "sigma_th2"), "--sigma-th2");
  EXPECT_EQ(hl::flag_of("system", "name"), "--system");
  EXPECT_EQ(hl::flag_of("integrator", "name"), "--integrator");
  EXPECT_EQ(hl::flag_of("integrator", "rtol"), "--rtol");
}

TEST(LearnerKeys, CoverEveryParameterAndRoundTrip) {
  // Each key writes its own member and nothing else: set a non-default value through the table and
  // read every key back.
  for (const auto& k : hl::learner_keys()) {
    if (!k.set) continue;
    hl::LearnerParams p;
    hl::KeyValue v = k.get(p);
    if (k.spec.type == hl::KeyType::boolean) v = !hl::as_bool(v);
    else if (k.spec.type == hl::KeyType::choice) v = k.spec.choices.back() == hl::as_choice(v) ? k.spec.choices.front() : k.spec.choices.back();
    else if (k.spec.type == hl::KeyType::integer) v = hl::as_integer(v) + 1;
    else v = hl::as_real(v) * 0.5 + (hl::as_real(v) == 0 ? 0.01 : 0.0);
    k.set(p, v);
    for (const auto& other : hl::learner_keys()) {
      if (!other.get) continue;
      const hl::KeyValue expect = other.spec.name == k.spec.name ? v : other.get(hl::LearnerParams{});
      EXPECT_EQ(hl::to_string(other.get(p)), hl::to_string(expect)) << "setting " << k.spec.name << " changed " << other.spec.name;
    }
  }
}

TEST(LearnerKeys, DocumentedDefaultsAreTheStructs) {
  // The first word of default_text ("0.75", "40000 (serpent: 200000)") is LearnerParams{}'s value.
  const hl::LearnerParams d;
  int checked = 0;
  for (const auto& k : hl::learner_keys()) {
    if (!k.get || k.spec.default_text.empty()) continue;
    const std::string word = k.spec.default_text.substr(0, k.spec.default_text.find(' '));
    const hl::KeyValue v = k.get(d);
    if (k.spec.type == hl::KeyType::real || k.spec.type == hl::KeyType::integer) {
      char* end = nullptr;
      const double doc = std::strtod(word.c_str(), &end);
      ASSERT_EQ(*end, '\0') << k.spec.name << ": '" << k.spec.default_text << "'";
      EXPECT_NEAR(doc, hl::as_real(v), 1e-12 * std::abs(doc)) << k.spec.name;
      ++checked;
    } else if (word != "the") {
      EXPECT_EQ(word, hl::to_string(v)) << k.spec.name;
      ++checked;
    }
  }
  EXPECT_GE(checked, 25);
}

TEST(LearnerKeys, OutOfRangeIsRefusedNamingTheKey) {
  int checked = 0;
  for (const auto& k : hl::learner_keys()) {
    const double bad = outside(k.spec);
    if (!k.set || std::isnan(bad)) continue;
    try {
      hl::resolve_learner_params("value", nullptr, {{k.spec.name, value_of(k.spec, bad)}});
      ADD_FAILURE() << k.spec.name << " = " << bad << " was accepted";
    } catch (const hl::ValidationError& e) {
      EXPECT_EQ(e.culprit(), k.spec.name);
      ++checked;
    }
  }
  EXPECT_GE(checked, 20);
}

TEST(LearnerKeys, ModeThenSystemDefaultsThenExplicitKeys) {
  // The one order: a system's defaults see the mode's values, explicit keys win over both.
  const auto scale = [](hl::LearnerParams p) {
    p.sigma_th2 *= 1e-4;
    return p;
  };
  EXPECT_DOUBLE_EQ(hl::resolve_learner_params("oriented", scale, {}).sigma_th2, 0.05 * 0.05 * 1e-4);
  EXPECT_DOUBLE_EQ(hl::resolve_learner_params("value", scale, {}).sigma_th2, 0.025 * 0.025 * 1e-4);
  EXPECT_DOUBLE_EQ(hl::resolve_learner_params("oriented", scale, {{"sigma_th2", 1e-3}}).sigma_th2, 1e-3);
  EXPECT_THROW(hl::resolve_learner_params("greedy", nullptr, {}), hl::ValidationError);
  EXPECT_THROW(hl::resolve_learner_params("value", nullptr, {{"alhpa", 0.5}}), hl::ValidationError);
}
