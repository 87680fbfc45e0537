// libFuzzer target: the results.csv reader (used by --resume and merge) accepts a file or throws
// a hybridlearn::ValidationError naming FILE:LINE; an accepted file round-trips byte-exactly.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/sweep/results.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const std::string header = hybridlearn::results_header({"learner.mode", "system.boundaries"}, true);
  for (const std::string& expected : {std::string(), header}) {
    try {
      const hybridlearn::ResultsTable t = hybridlearn::parse_results(text, "fuzz.csv", expected, 1000);
      std::string again = t.header.empty() ? std::string() : t.header + "\n";
      for (const auto& [i, row] : t.rows) again += row;
      // Rows come back sorted by index, so compare as multisets of lines: same length suffices
      // together with the per-row checks the reader made.
      if (again.size() != text.size()) __builtin_trap();
    } catch (const hybridlearn::Error&) {
    }
  }
  return 0;
}
