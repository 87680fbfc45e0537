#include "hybridlearn/integrators/cvode_integrator.hpp"

#include <string>
#include <vector>

namespace hybridlearn {
namespace {

using LaneContext = CvodeIntegrator::LaneContext;

int rhs(double, const double* y, double* ydot, void* user) {
  const auto* c = static_cast<const LaneContext*>(user);
  c->sys->flow(1, 1, y, c->u.data(), c->params.empty() ? nullptr : c->params.data(), ydot);
  return 0;
}

int guards(double, const double* y, double* g, void* user) {
  guard_values(static_cast<const LaneContext*>(user)->faces, y, 1, g);
  return 0;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(CvodeOptions options) : options_(options) {}
CvodeIntegrator::~CvodeIntegrator() = default;

void CvodeIntegrator::begin(const LearnerBatch& b) {
  const BatchShape& sh = b.shape();
  const int nI = sh.n_internal, eta = sh.eta;
  ctx_.sys = &b.system();
  ctx_.u.resize(static_cast<std::size_t>(sh.n_input));
  ctx_.params.resize(static_cast<std::size_t>(sh.n_params));
  ctx_.normals.resize(static_cast<std::size_t>(eta * nI));
  ctx_.centre.resize(static_cast<std::size_t>(nI));
  ctx_.offsets.resize(static_cast<std::size_t>(eta));
  // The general form (no axis shortcut), as CVODE has always evaluated the guards.
  ctx_.faces = LaneBoundaries{nI, eta, ctx_.normals.data(), ctx_.centre.data(), ctx_.offsets.data(), 1};
  y_.resize(static_cast<std::size_t>(sh.n_ode()));
  session_ = std::make_unique<CvodeSession>(sh.n_ode(), eta, rhs, guards, &ctx_, options_);
  const std::vector<int> up(static_cast<std::size_t>(eta), 1);
  session_->set_root_directions(up.data());
}

void CvodeIntegrator::step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) {
  for (int l : lanes) {
    gather_lane(b, l);
    segment(b, plan, l, r);
  }
}

void CvodeIntegrator::gather_lane(const LearnerBatch& b, int l) {
  const BatchShape& sh = b.shape();
  auto gather = [&](const AlignedVector<double>& src, std::vector<double>& dst) {
    for (std::size_t j = 0; j < dst.size(); ++j) dst[j] = src[b.at(static_cast<int>(j), l)];
  };
  gather(b.u, ctx_.u);
  gather(b.sys_params, ctx_.params);
  gather(b.normals, ctx_.normals);
  gather(b.centre, ctx_.centre);
  gather(b.offsets, ctx_.offsets);
  for (int j = 0; j < sh.n_ode(); ++j) y_[static_cast<std::size_t>(j)] = b.x[b.at(j, l)];
}

// The lane's whole segment: CVODE to its first upward guard crossing, or to the time limit.
void CvodeIntegrator::segment(LearnerBatch& b, const SegmentPlan& plan, int l, StepReport& r) {
  const auto L = static_cast<std::size_t>(l);
  const CvodeStats before = session_->stats();
  CvodeAdvance adv{};
  try {
    session_->reinit(b.t[L], y_.data());
    adv = session_->advance(plan.t_limit[L], y_.data());
  } catch (const CvodeError& e) {
    r.fail(l, LaneFailure::solver_error, 0.0, e.what());
    return;
  }
  const CvodeStats after = session_->stats();
  r.steps[L] += after.steps - before.steps;
  r.rhs_evals[L] += after.rhs_evals - before.rhs_evals;
  if (adv.reason != CvodeStop::root) {
    r.fail(l, LaneFailure::beyond_max_segment_time);
    return;
  }
  int which = -1;
  for (int i = 0; i < b.shape().eta && which < 0; ++i)
    if (session_->root_info()[static_cast<std::size_t>(i)] > 0) which = i;
  for (int j = 0; j < b.shape().n_ode(); ++j) b.x[b.at(j, l)] = y_[static_cast<std::size_t>(j)];
  b.t[L] = adv.t;
  r.end[L] = StepEnd::crossed;
  r.boundary[L] = which;
}

}  // namespace hybridlearn
