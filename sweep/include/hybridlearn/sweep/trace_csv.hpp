#pragma once
// --trace FILE.csv: one row per boundary hit of one lane, with everything Fig. 3 plots.
#include <cstdio>
#include <string>

#include "hybridlearn/core/learner.hpp"

namespace hybridlearn {

class CsvTrace final : public TraceSink {
 public:
  // Opens `path` for writing; throws ValidationError(culprit, ...) when it cannot.
  CsvTrace(const std::string& path, int lane, const std::string& culprit = "trace");
  ~CsvTrace() override;
  CsvTrace(const CsvTrace&) = delete;
  CsvTrace& operator=(const CsvTrace&) = delete;
  bool wants(int lane) const override { return lane == lane_; }
  void row(const TraceRow& r) override;
  void close();  // flushes; throws, naming the file and the cause, when a write failed (e.g. disk full)

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
  int lane_;
  bool header_ = false;
  int err_ = 0;  // errno of the first failed write, for close() to report (0: none seen)
};

}  // namespace hybridlearn
