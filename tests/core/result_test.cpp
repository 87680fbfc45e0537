// The result list (core/result.hpp): well formed, and every kind's cell round-trips and is
// refused by name when it does not hold a value of its kind.
#include "hybridlearn/core/result.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

TEST(ResultList, NamesAreUniqueAndSaveSlotsDense) { EXPECT_NO_THROW(check_result_fields()); }

TEST(ResultList, ColumnsFollowTheListAndWallTimeIsOptional) {
  std::vector<std::string> untimed, timed;
  for (const ResultField* f : result_columns(false)) untimed.push_back(f->name);
  for (const ResultField* f : result_columns(true)) timed.push_back(f->name);
  EXPECT_EQ(untimed.front(), "seed");
  EXPECT_EQ(untimed.back(), "failure");
  EXPECT_EQ(timed.size(), untimed.size() + 1);
  EXPECT_EQ(timed[timed.size() - 2], "wall_s");
  for (const auto& n : untimed) EXPECT_NE(n, "evaluation_rates");  // not a column
}

LaneResult sample() {
  LaneResult r;
  r.seed = 18446744073709551615ull;
  r.periodic = true;
  r.periodic_iterations = 321;
  r.greedy_rate = 0.1 + 0.2;  // not exactly representable: the 17-digit round trip
  r.pct_reference = 30.000000000000004;
  r.learning_hits = 10321;
  r.sim_time = 1234.5;
  r.failure = "none, really";
  return r;
}

TEST(ResultList, CellsRoundTripExactly) {
  const LaneResult r = sample();
  const auto cells = result_cells(r, true);
  ASSERT_EQ(cells.size(), result_columns(true).size());
  const LaneResult back = parse_result_cells(cells, true);
  EXPECT_EQ(result_cells(back, true), cells);
  EXPECT_EQ(back.greedy_rate, r.greedy_rate);
  EXPECT_EQ(back.periodic_iterations, 321);
  EXPECT_EQ(back.steady_iterations, -1);  // empty cell: none
  EXPECT_TRUE(std::isnan(back.pct_bound));
}

std::string cell(const LaneResult& r, const std::string& name) {
  const auto cols = result_columns(false);
  const auto cells = result_cells(r, false);
  for (std::size_t j = 0; j < cols.size(); ++j)
    if (cols[j]->name == name) return cells[j];
  return "(no column " + name + ")";
}

TEST(ResultList, EmptyCellsAreNoneNotZero) {
  LaneResult r;  // nothing reached, nothing failed
  EXPECT_EQ(cell(r, "periodic_iterations"), "");
  EXPECT_EQ(cell(r, "hits_to_target"), "");
  EXPECT_EQ(cell(r, "pct_reference"), "");
  EXPECT_EQ(cell(r, "greedy_rate"), "0");
  r.status = LearnerStatus::failed;
  EXPECT_EQ(cell(r, "greedy_rate"), "") << "a failed learner has no rate";
}

// Each damage is one column's cell; the error names the column and quotes the cell.
TEST(ResultList, BadCellsAreRefusedByColumn) {
  const auto cols = result_columns(false);
  const auto good = result_cells(sample(), false);
  auto with = [&](const char* name, const std::string& cell) {
    auto c = good;
    for (std::size_t j = 0; j < cols.size(); ++j)
      if (std::string(cols[j]->name) == name) c[j] = cell;
    return c;
  };
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {with("seed", "-5"), "seed '-5' is not a non-negative integer"},
      {with("status", "maybe"), "status 'maybe' is not ok or failed"},
      {with("periodic", "2"), "periodic '2' must be 0 or 1"},
      {with("periodic_iterations", "3x1"), "periodic_iterations '3x1' is not a non-negative integer"},
      {with("periodic_iterations", ""), "periodic_iterations must be an integer exactly when periodic is 1"},
      {with("steady_iterations", "40"), "steady_iterations must be an integer exactly when steady is 1"},
      {with("learning_hits", ""), "learning_hits '' is not a non-negative integer"},
      {with("sim_time", "fast"), "sim_time 'fast' is not a number"},
  };
  for (const auto& [cells, message] : cases) {
    try {
      parse_result_cells(cells, false);
      ADD_FAILURE() << message;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  auto short_row = good;
  short_row.pop_back();
  EXPECT_THROW(parse_result_cells(short_row, false), Error);
}

}  // namespace
}  // namespace hybridlearn
