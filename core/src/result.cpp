#include "hybridlearn/core/result.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <type_traits>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

constexpr long long kMaxCount = 1LL << 62;

std::string real_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

long long parse_count(const std::string& s) {
  if (s.empty() || s.size() > 20) throw Error("is not a non-negative integer");
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v < 0 || v > kMaxCount) throw Error("is not a non-negative integer");
  return v;
}
std::uint64_t parse_seed(const std::string& s) {
  if (s.empty() || s.size() > 20 || s[0] == '-' || s[0] == '+') throw Error("is not a non-negative integer");
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') throw Error("is not a non-negative integer");
  return v;
}
double parse_real(const std::string& s) {
  if (s.empty() || s.size() > 40) throw Error("is not a number");
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (*end != '\0') throw Error("is not a number");
  return v;
}

// One cell of a field, by its kind (the list's comment in result.hpp).
template <class T>
std::string cell_of(const T& v, ResultKind kind, bool failed) {
  if constexpr (std::is_same_v<T, std::uint64_t>) return std::to_string(v);
  else if constexpr (std::is_same_v<T, LearnerStatus>) return v == LearnerStatus::failed ? "failed" : "ok";
  else if constexpr (std::is_same_v<T, bool>) return v ? "1" : "0";
  else if constexpr (std::is_same_v<T, long>) return kind == ResultKind::hits && v < 0 ? "" : std::to_string(v);
  else if constexpr (std::is_same_v<T, double>) {
    if ((kind == ResultKind::rate && failed) || (kind == ResultKind::maybe && std::isnan(v))) return "";
    return real_text(v);
  } else if constexpr (std::is_same_v<T, std::string>) return v;
  else return "";  // rates: not a column
}

template <class T>
void value_of(T& v, ResultKind kind, const std::string& s) {
  if constexpr (std::is_same_v<T, std::uint64_t>) v = parse_seed(s);
  else if constexpr (std::is_same_v<T, LearnerStatus>) {
    if (s != "ok" && s != "failed") throw Error("is not ok or failed");
    v = s == "ok" ? LearnerStatus::ok : LearnerStatus::failed;
  } else if constexpr (std::is_same_v<T, bool>) {
    if (s != "0" && s != "1") throw Error("must be 0 or 1");
    v = s == "1";
  } else if constexpr (std::is_same_v<T, long>) {
    v = kind == ResultKind::hits && s.empty() ? -1 : static_cast<long>(parse_count(s));
  } else if constexpr (std::is_same_v<T, double>) {
    const bool may_be_empty = kind == ResultKind::rate || kind == ResultKind::maybe;
    v = may_be_empty && s.empty() ? std::numeric_limits<double>::quiet_NaN() : parse_real(s);
  } else if constexpr (std::is_same_v<T, std::string>) v = s;
}

bool is_column(ResultColumn c, bool timed) { return c == ResultColumn::always || (timed && c == ResultColumn::timed); }

// periodic_iterations is a count exactly when periodic is 1 (and steady_iterations, steady).
void check_pairs(const LaneResult& r) {
  r.for_each_field([&](const char* name, const auto& flag, ResultKind kind, ResultColumn, int) {
    if (kind != ResultKind::flag) return;
    const std::string partner = std::string(name) + "_iterations";
    r.for_each_field([&](const char* other, const auto& v, ResultKind, ResultColumn, int) {
      if constexpr (std::is_same_v<std::decay_t<decltype(v)>, long> && std::is_same_v<std::decay_t<decltype(flag)>, bool>)
        if (partner == other && (v >= 0) != flag)
          throw Error(partner + " must be an integer exactly when " + name + " is 1");
    });
  });
}

}  // namespace

const std::vector<ResultField>& result_fields() {
  static const std::vector<ResultField> fields = {
#define HYBRIDLEARN_RESULT_ROW(name, type, kind, column, save, doc) \
  {#name, ResultKind::kind, ResultColumn::column, save, doc},
      HYBRIDLEARN_RESULT_FIELDS(HYBRIDLEARN_RESULT_ROW)
#undef HYBRIDLEARN_RESULT_ROW
  };
  return fields;
}

std::vector<const ResultField*> result_columns(bool timed) {
  std::vector<const ResultField*> out;
  for (const ResultField& f : result_fields())
    if (is_column(f.column, timed)) out.push_back(&f);
  return out;
}

std::vector<std::string> result_cells(const LaneResult& r, bool timed) {
  std::vector<std::string> cells;
  r.for_each_field([&](const char*, const auto& v, ResultKind kind, ResultColumn column, int) {
    if (is_column(column, timed)) cells.push_back(cell_of(v, kind, r.failed()));
  });
  return cells;
}

LaneResult parse_result_cells(const std::vector<std::string>& cells, bool timed) {
  LaneResult r;
  std::size_t j = 0;
  r.for_each_field([&](const char* name, auto& v, ResultKind kind, ResultColumn column, int) {
    if (!is_column(column, timed)) return;
    if (j >= cells.size()) throw Error(std::string("column ") + name + " is missing");
    const std::string& cell = cells[j++];
    try {
      value_of(v, kind, cell);
    } catch (const Error& e) {
      throw Error(std::string(name) + " '" + cell.substr(0, 40) + "' " + e.what());
    }
  });
  if (j != cells.size()) throw Error("has " + std::to_string(cells.size() - j) + " result cells too many");
  check_pairs(r);
  r.finished = true;
  return r;
}

void check_result_fields() {
  std::set<std::string> names;
  std::set<int> slots;
  for (const ResultField& f : result_fields()) {
    if (!names.insert(f.name).second) throw Error(std::string("result field ") + f.name + " is declared twice");
    if (f.save >= 0 && !slots.insert(f.save).second)
      throw Error(std::string("result field ") + f.name + " reuses save slot " + std::to_string(f.save));
  }
  if (!slots.empty() && (*slots.begin() != 0 || *slots.rbegin() != static_cast<int>(slots.size()) - 1))
    throw Error("the result fields' save slots are not 0.." + std::to_string(slots.size() - 1));
}

}  // namespace hybridlearn
