// results.csv: rows written and read back byte-exactly; every kind of damage is refused with the
// file and line named.
#include "hybridlearn/sweep/results.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

LaneResult sample(bool converged, bool failed, const std::vector<ReferenceRate>& refs) {
  LaneResult r;
  r.seed = 18446744073709551615ull;
  r.periodic = converged;
  r.periodic_iterations = converged ? 321 : -1;
  r.learning_hits = 10321;
  r.explore_hits = 77;
  r.greedy_rate = 0.1 + 0.2;  // not exactly representable: checks the 17-digit round trip
  r.sim_time = 1234.5;
  r.integrator_steps = 9;
  r.rhs_evals = 54;
  r.status = failed ? LearnerStatus::failed : LearnerStatus::ok;
  if (failed) r.failure = "CVODE: CV_TOO_MUCH_WORK, at t = 1.5 \"lane 3\"";
  r.wall_s = 0.25;
  set_percentages(r, refs);
  return r;
}

const std::vector<std::string> kCoords = {"learner.mode", "system.boundaries"};
const std::vector<ReferenceRate> kRefs = {{"sinusoid", 1.0}, {"bound", 2.0}};

TEST(ResultsCsv, RoundTripIsByteExact) {
  const std::string h = results_header(kCoords, true);
  std::string text = h + "\n";
  text += format_result_row(0, 0, 0, {"value", "4"}, sample(true, false, kRefs), true);
  text += format_result_row(1, 0, 1, {"value, odd", "4"}, sample(false, false, kRefs), true);
  text += format_result_row(2, 1, 0, {"literal", "8"}, sample(false, true, {}), true);
  const ResultsTable t = parse_results(text, "r.csv", h, 3);
  ASSERT_EQ(t.rows.size(), 3u);
  std::string again = t.header + "\n";
  for (const auto& [i, row] : t.rows) again += row;
  EXPECT_EQ(again, text);
  const auto f = split_csv_line(t.rows.at(0).substr(0, t.rows.at(0).size() - 1));
  ASSERT_EQ(f.size(), results_columns(kCoords, true).size());
  EXPECT_EQ(std::stod(f[9]), 0.1 + 0.2);         // greedy_rate bit-exact
  EXPECT_EQ(std::stod(f[11]), 100 * (0.1 + 0.2) / 2.0);  // pct_bound
  EXPECT_EQ(f[8], "321");
  const auto g = split_csv_line(t.rows.at(2).substr(0, t.rows.at(2).size() - 1));
  EXPECT_EQ(g[6], "failed");
  EXPECT_EQ(g.back(), "CVODE: CV_TOO_MUCH_WORK, at t = 1.5 \"lane 3\"");
  EXPECT_EQ(g[9], "");  // no rate for a failed lane
}

TEST(ResultsCsv, SplitHandlesQuotes) {
  EXPECT_EQ(split_csv_line("a,\"b,c\",\"d\"\"e\","), (std::vector<std::string>{"a", "b,c", "d\"e", ""}));
  EXPECT_THROW(split_csv_line("a,\"b"), Error);
  EXPECT_THROW(split_csv_line("a,\"b\"c"), Error);
  EXPECT_THROW(split_csv_line("a,b\"c"), Error);
}

struct Damage {
  const char* what;
  std::string (*apply)(std::string);
  std::string message;
};

void PrintTo(const Damage& d, std::ostream* os) { *os << d.what; }

class ResultsCsvRejects : public testing::TestWithParam<Damage> {};

TEST_P(ResultsCsvRejects, NamingTheLine) {
  const std::string h = results_header(kCoords, false);
  std::string text = h + "\n" + format_result_row(0, 0, 0, {"value", "4"}, sample(true, false, kRefs), false) +
                     format_result_row(1, 0, 1, {"value", "4"}, sample(false, false, kRefs), false);
  try {
    parse_results(GetParam().apply(text), "r.csv", h, 2);
    FAIL() << GetParam().what;
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().message), std::string::npos) << GetParam().what << ": " << e.what();
  }
}

std::string replace_first(std::string s, const std::string& a, const std::string& b) {
  return s.replace(s.find(a), a.size(), b);
}

INSTANTIATE_TEST_SUITE_P(
    Table, ResultsCsvRejects,
    testing::Values(
        Damage{"truncated last row", [](std::string s) { return s.substr(0, s.size() - 7); }, "r.csv:3: the last row has no newline"},
        Damage{"other header", [](std::string s) { return replace_first(s, "learner.mode", "learner.alpha"); }, "r.csv:1: header is"},
        Damage{"missing field", [](std::string s) { return replace_first(s, ",value,", ","); }, "r.csv:2: has"},
        Damage{"index out of range", [](std::string s) { return replace_first(s, "\n1,0,1,", "\n9,0,1,"); }, "r.csv:3: learner index '9'"},
        Damage{"duplicate learner", [](std::string s) { return replace_first(s, "\n1,0,1,", "\n0,0,1,"); }, "r.csv:3: learner 0 appears twice"},
        Damage{"bad status", [](std::string s) { return replace_first(s, ",ok,", ",maybe,"); }, "r.csv:2: status 'maybe'"},
        Damage{"bad number", [](std::string s) { return replace_first(s, ",321,", ",3x1,"); }, "r.csv:2: periodic_iterations"},
        Damage{"steady without its hit", [](std::string s) { return replace_first(s, ",0,,,,,,,\n", ",1,,,,,,,\n"); }, "r.csv:2: steady_iterations"},
        Damage{"bad hits_to_target", [](std::string s) { return replace_first(s, ",0,,,,,,,\n", ",0,,,,,,x,\n"); }, "r.csv:2: hits_to_target"},
        Damage{"bad window rate", [](std::string s) { return replace_first(s, ",0,,,,,,,\n", ",0,,y,,,,,\n"); }, "r.csv:2: best_window_rate"},
        Damage{"bad ceiling", [](std::string s) { return replace_first(s, ",0,,,,,,,\n", ",0,,,,z,,,\n"); }, "r.csv:2: ceiling"},
        Damage{"bad seed", [](std::string s) { return replace_first(s, ",18446744073709551615,", ",-5,"); }, "r.csv:2: seed '-5' is not a non-negative integer"},
        Damage{"nul byte", [](std::string s) { s[s.size() / 2] = '\0'; return s; }, "r.csv:"},
        Damage{"unterminated quote", [](std::string s) { return replace_first(s, ",value,", ",\"value,"); }, "r.csv:2:"},
        Damage{"empty file", [](std::string) { return std::string(); }, "r.csv: empty results file"}));

TEST(ResultsCsv, AtomicWriteReplacesAndLeavesNoTemporary) {
  const std::string path = testing::TempDir() + "atomic.csv";
  write_file_atomic(path, "one\n");
  write_file_atomic(path, "two\n");
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(s, "two\n");
  std::ifstream tmp(path + ".tmp");
  EXPECT_FALSE(tmp.good());
  EXPECT_THROW(write_file_atomic("/nonexistent/dir/x.csv", "x"), ValidationError);
}

}  // namespace
}  // namespace hybridlearn
