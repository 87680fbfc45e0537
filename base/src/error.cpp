#include "hybridlearn/base/error.hpp"

#include <algorithm>
#include <sstream>

namespace hybridlearn {

std::string number_text(double v, int digits) {
  std::ostringstream o;
  o.precision(digits);
  o << v;
  return o.str();
}

namespace {
// Optimal string alignment distance: insertions, deletions, substitutions, adjacent swaps.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}
}  // namespace

std::string nearest_name(std::string_view word, const std::vector<std::string>& names) {
  const std::size_t allowed = word.size() <= 4 ? 1 : 2;
  std::size_t best = allowed + 1;
  std::string found;
  bool tie = false;
  for (const std::string& n : names) {
    const std::size_t dist = edit_distance(word, n);
    if (dist < best) {
      best = dist;
      found = n;
      tie = false;
    } else if (dist == best) {
      tie = true;
    }
  }
  return best <= allowed && !tie ? found : "";
}

}  // namespace hybridlearn
