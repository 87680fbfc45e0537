#pragma once
// The accurate reference backend: each lane is integrated by CVODE (Adams + fixed point) with the
// eta guards as root functions (upward crossings only), one CVODE memory reused across all
// segments and lanes with CVodeReInit. A CVODE failure fails only that lane.
#include "hybridlearn/core/integrator.hpp"
#include "hybridlearn/integrators/cvode_session.hpp"

namespace hybridlearn {

class CvodeIntegrator final : public SegmentIntegrator {
 public:
  explicit CvodeIntegrator(CvodeOptions options = {}) : options_(options) {}
  std::string_view name() const override { return "cvode"; }
  void run(LearnerBatch& batch, HitHandler& handler) override;
  const CvodeOptions& options() const noexcept { return options_; }

 private:
  CvodeOptions options_;
};

}  // namespace hybridlearn
