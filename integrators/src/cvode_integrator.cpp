#include "hybridlearn/integrators/cvode_integrator.hpp"

#include <sstream>
#include <string>
#include <vector>

namespace hybridlearn {
namespace {

// What CVODE's callbacks see: one lane's problem, gathered contiguous at each segment start.
struct LaneContext {
  const HybridSystem* sys = nullptr;
  int n_internal = 0, eta = 0;
  std::vector<double> u, params, normals, centre, offsets;
};

int rhs(double, const double* y, double* ydot, void* user) {
  const auto* c = static_cast<const LaneContext*>(user);
  c->sys->flow(1, 1, y, c->u.data(), c->params.empty() ? nullptr : c->params.data(), ydot);
  return 0;
}

int guards(double, const double* y, double* g, void* user) {
  const auto* c = static_cast<const LaneContext*>(user);
  for (int i = 0; i < c->eta; ++i) {
    double s = 0.0;
    for (int j = 0; j < c->n_internal; ++j) s += c->normals[static_cast<std::size_t>(i * c->n_internal + j)] * (y[j] - c->centre[static_cast<std::size_t>(j)]);
    g[i] = s - c->offsets[static_cast<std::size_t>(i)];
  }
  return 0;
}

}  // namespace

void CvodeIntegrator::run(LearnerBatch& b, HitHandler& handler) {
  const BatchShape& sh = b.shape();
  const int no = sh.n_ode(), nI = sh.n_internal, eta = sh.eta, m = sh.n_input, np = sh.n_params;
  LaneContext ctx;
  ctx.sys = &b.system();
  ctx.n_internal = nI;
  ctx.eta = eta;
  ctx.u.resize(static_cast<std::size_t>(m));
  ctx.params.resize(static_cast<std::size_t>(np));
  ctx.normals.resize(static_cast<std::size_t>(eta * nI));
  ctx.centre.resize(static_cast<std::size_t>(nI));
  ctx.offsets.resize(static_cast<std::size_t>(eta));
  CvodeSession session(no, eta, rhs, guards, &ctx, options_);
  const std::vector<int> up(static_cast<std::size_t>(eta), 1);
  session.set_root_directions(up.data());
  std::vector<double> y(static_cast<std::size_t>(no));
  for (int l = 0; l < b.lanes(); ++l) {
    const auto L = static_cast<std::size_t>(l);
    for (int j = 0; j < np; ++j) ctx.params[static_cast<std::size_t>(j)] = b.sys_params[b.at(j, l)];
    for (int j = 0; j < eta * nI; ++j) ctx.normals[static_cast<std::size_t>(j)] = b.normals[b.at(j, l)];
    for (int j = 0; j < nI; ++j) ctx.centre[static_cast<std::size_t>(j)] = b.centre[b.at(j, l)];
    while (b.active(l)) {
      for (int j = 0; j < m; ++j) ctx.u[static_cast<std::size_t>(j)] = b.u[b.at(j, l)];
      for (int i = 0; i < eta; ++i) ctx.offsets[static_cast<std::size_t>(i)] = b.offsets[b.at(i, l)];
      for (int j = 0; j < no; ++j) y[static_cast<std::size_t>(j)] = b.x[b.at(j, l)];
      const CvodeStats before = session.stats();
      CvodeAdvance adv{};
      try {
        session.reinit(b.t[L], y.data());
        adv = session.advance(b.t[L] + b.params(l).max_segment_time, y.data());
      } catch (const CvodeError& e) {
        b.fail_lane(l, e.what());
        break;
      }
      const CvodeStats after = session.stats();
      b.steps[L] += after.steps - before.steps;
      b.rhs_evals[L] += after.rhs_evals - before.rhs_evals;
      if (adv.reason != CvodeStop::root) {
        std::ostringstream why;
        why << "no boundary crossing within max_segment_time=" << b.params(l).max_segment_time << " from t=" << b.t[L];
        b.fail_lane(l, why.str());
        break;
      }
      int which = -1;
      for (int i = 0; i < eta; ++i)
        if (session.root_info()[static_cast<std::size_t>(i)] > 0) {
          which = i;
          break;
        }
      for (int j = 0; j < no; ++j) b.x[b.at(j, l)] = y[static_cast<std::size_t>(j)];
      b.t[L] = adv.t;
      b.hit[L] = which;
      const int lane = l;
      handler.on_hits(b, std::span<const int>(&lane, 1));
    }
  }
}

}  // namespace hybridlearn
