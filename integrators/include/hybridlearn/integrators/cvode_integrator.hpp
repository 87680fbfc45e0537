#pragma once
// The accurate reference backend: each lane is integrated by CVODE (Adams + fixed point) with the
// eta guards (guards.hpp) as root functions (upward crossings only), one CVODE memory reused
// across all segments and lanes with CVodeReInit. Under the Simulator one "step" takes each given
// lane through its whole segment: CVODE's own root finding locates the crossing (its numbers are
// the reference), up to the segment's max_segment_time limit. A CVODE failure fails only that lane.
#include <memory>
#include <vector>

#include "hybridlearn/core/guards.hpp"
#include "hybridlearn/core/simulator.hpp"
#include "hybridlearn/integrators/cvode_session.hpp"

namespace hybridlearn {

class CvodeIntegrator final : public SimulatedIntegrator {
 public:
  explicit CvodeIntegrator(CvodeOptions options = {});
  ~CvodeIntegrator() override;
  std::string_view name() const override { return "cvode"; }
  const CvodeOptions& options() const noexcept { return options_; }

  void begin(const LearnerBatch& b) override;
  void start_segments(LearnerBatch&, const SegmentPlan&, std::span<const int>, StepReport&) override {}
  void step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) override;

  // What CVODE's callbacks see: one lane's problem, gathered contiguous at each segment start.
  struct LaneContext {
    const HybridSystem* sys = nullptr;
    LaneBoundaries faces;  // into normals / centre / offsets below, stride 1
    std::vector<double> u, params, normals, centre, offsets;
  };

 private:
  void gather_lane(const LearnerBatch& b, int lane);
  void segment(LearnerBatch& b, const SegmentPlan& plan, int lane, StepReport& r);

  CvodeOptions options_;
  LaneContext ctx_;
  std::unique_ptr<CvodeSession> session_;
  std::vector<double> y_;
};

}  // namespace hybridlearn
