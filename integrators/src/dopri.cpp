#include "hybridlearn/integrators/dopri.hpp"

#include "dopri_lanes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include "hybridlearn/base/aligned.hpp"

namespace hybridlearn {

namespace {

// Dormand-Prince 5(4) tableau (Hairer, Norsett & Wanner, Table 5.2).
// The flows are autonomous, so the stage times c_i are not needed.
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784, a76 = 11.0 / 84;
// Continuous extension of order 4 (Hairer, Norsett & Wanner, dopri5's CONTD5).
constexpr double d1 = -12715105075.0 / 11282082432.0, d3 = 87487479700.0 / 32700410799.0,
                 d4 = -10690763975.0 / 1880347072.0, d5 = 701980252875.0 / 199316789632.0,
                 d6 = -1453857185.0 / 822651844.0, d7 = 69997945.0 / 29380423.0;

// Calls f(c0, cols) for each maximal run of kLanePad-lane blocks (of a batch of stride S) that
// holds one of `lanes` (ascending or not).
template <class F>
void for_each_block_run(std::span<const int> lanes, int S, std::vector<char>& used, F&& f) {
  const int blocks = S / kLanePad;
  used.assign(static_cast<std::size_t>(blocks), 0);
  for (int l : lanes) used[static_cast<std::size_t>(l / kLanePad)] = 1;
  for (int b = 0; b < blocks;) {
    if (!used[static_cast<std::size_t>(b)]) {
      ++b;
      continue;
    }
    int e = b;
    while (e < blocks && used[static_cast<std::size_t>(e)]) ++e;
    f(b * kLanePad, (e - b) * kLanePad);
    b = e;
  }
}

}  // namespace

// Per-run scratch: seven stages and two state buffers, (n_ode x stride) each.
struct BatchedDopriIntegrator::Work {
  int n = 0, S = 0, m = 0, np = 0;
  bool dense = false;  // keep each step's start (y0, k1) for dense output: general flows only
  const HybridSystem* sys = nullptr;
  AlignedVector<double> k[7], ytmp, ynew, hh, err;  // the step size itself is the batch's step_h
  AlignedVector<std::int64_t> seg_steps;
  AlignedVector<double> y0, k1;  // the last accepted step's start, for dense output
  // compact scratch for recomputing k1 of lanes that start a new segment
  AlignedVector<double> cx, cu, cp, cdx;
  std::vector<char> used_blocks;  // step(): blocks of kLanePad lanes with a stepping lane
  void resize(const LearnerBatch& b) {
    const BatchShape& sh = b.shape();
    sys = &b.system();
    n = sh.n_ode();
    S = b.stride();
    m = sh.n_input;
    np = sh.n_params;
    dense = !sys->internal_rate_is_input();
    const auto N = static_cast<std::size_t>(n) * S, L = static_cast<std::size_t>(S);
    for (auto& v : k) v.assign(N, 0.0);
    for (auto* v : {&ytmp, &ynew, &cx, &cdx}) v->assign(N, 0.0);
    for (auto* v : {&hh, &err}) v->assign(L, 0.0);
    y0.assign(dense ? N : 0, 0.0);
    k1.assign(dense ? N : 0, 0.0);
    seg_steps.assign(L, 0);
    cu.assign(static_cast<std::size_t>(std::max(1, m)) * S, 0.0);
    cp.assign(static_cast<std::size_t>(std::max(1, np)) * S, 0.0);
  }
};

BatchedDopriIntegrator::BatchedDopriIntegrator(DopriOptions options)
    : options_(options), w_(std::make_unique<Work>()) {}
BatchedDopriIntegrator::~BatchedDopriIntegrator() = default;

void BatchedDopriIntegrator::begin(const LearnerBatch& b) { w_->resize(b); }

// First step of each new segment, and k1 = f(y): one flow call for just these lanes, compacted,
// so the batch pays nothing for lanes in mid-segment; or, when the compact call would cost as
// many blocks of lanes as the whole batch (small batches), the flow of the whole batch in place,
// without the gathers. A lane's rate is the same either way (HybridSystem::flow is lanewise).
void BatchedDopriIntegrator::start_segments(LearnerBatch& b, const SegmentPlan&, std::span<const int> lanes,
                                            StepReport& r) {
  Work& w = *w_;
  for (int l : lanes) {
    const auto L = static_cast<std::size_t>(l);
    w.seg_steps[L] = 0;
    if (!(b.step_h[L] > 0.0)) b.step_h[L] = options_.h_init;
  }
  const int n = w.n, S = w.S, nc = static_cast<int>(lanes.size()), C = padded_lanes(nc);
  const double* params = w.np ? b.sys_params.data() : nullptr;
  const bool whole = C >= S;
  if (whole) {
    w.sys->flow(b.lanes(), S, b.x.data(), b.u.data(), params, w.cdx.data());
  } else {
    gather_lanes(b.x.data(), n, S, lanes, C, w.cx.data());  // padded with a real lane
    gather_lanes(b.u.data(), w.m, S, lanes, C, w.cu.data());
    gather_lanes(b.sys_params.data(), w.np, S, lanes, C, w.cp.data());
    w.sys->flow(nc, C, w.cx.data(), w.cu.data(), w.np ? w.cp.data() : nullptr, w.cdx.data());
  }
  const int cols = whole ? S : C;
  for (int c = 0; c < nc; ++c) {
    const int l = lanes[static_cast<std::size_t>(c)];
    const std::size_t col = static_cast<std::size_t>(whole ? l : c);
    for (int row = 0; row < n; ++row) w.k[0][b.at(row, l)] = w.cdx[static_cast<std::size_t>(row) * cols + col];
    ++r.rhs_evals[static_cast<std::size_t>(l)];
  }
}

void BatchedDopriIntegrator::step(LearnerBatch& b, const SegmentPlan& plan, std::span<const int> lanes, StepReport& r) {
  Work& w = *w_;
  std::fill(w.hh.begin(), w.hh.end(), 0.0);  // lanes not stepping stay where they are
  for (int l : lanes) {
    const auto L = static_cast<std::size_t>(l);
    w.hh[L] = std::min(b.step_h[L], plan.t_end[L] - b.t[L]);
  }
  // Only the blocks of kLanePad lanes that hold a stepping lane: lanes that finished early (or
  // wait at a hit) would otherwise cost the whole batch's width until the last lane is done.
  for_each_block_run(lanes, w.S, w.used_blocks, [&](int c0, int cols) {
    stages(b, c0, cols);
    error_norms(b, c0, cols);
  });
  for (int l : lanes) finish_step(b, plan, l, r);
}

// k2..k7 and the 5th-order solution ynew for columns [c0, c0 + cols), each stage one flow call.
void BatchedDopriIntegrator::stages(LearnerBatch& b, int c0, int cols) {
  Work& w = *w_;
  const int n = w.n, S = w.S;
  const auto o = static_cast<std::size_t>(c0);
  const double *y = b.x.data() + o, *hh = w.hh.data() + o;
  std::array<const double*, 7> k;
  for (std::size_t j = 0; j < 7; ++j) k[j] = w.k[j].data() + o;
  const double* params = w.np ? b.sys_params.data() + o : nullptr;
  // The flow of the batch's own lanes only: a run's last block may end in padding lanes, and a
  // kernel that sees a short tail computes it lane by lane (kernels/serpent_blocks.inc).
  const int real = std::min(cols, b.lanes() - c0);
  auto f = [&](const double* x, double* dx) { w.sys->flow(real, S, x, b.u.data() + o, params, dx); };
  auto stage = [&](const auto& ks, const auto& a, int out) {
    dopri_combine(static_cast<int>(ks.size()), n, S, cols, y, hh, ks.data(), a.data(), w.ytmp.data() + o);
    f(w.ytmp.data() + o, w.k[static_cast<std::size_t>(out)].data() + o);
  };
  using P = const double*;
  stage(std::array<P, 1>{k[0]}, std::array{a21}, 1);
  stage(std::array<P, 2>{k[0], k[1]}, std::array{a31, a32}, 2);
  stage(std::array<P, 3>{k[0], k[1], k[2]}, std::array{a41, a42, a43}, 3);
  stage(std::array<P, 4>{k[0], k[1], k[2], k[3]}, std::array{a51, a52, a53, a54}, 4);
  stage(std::array<P, 5>{k[0], k[1], k[2], k[3], k[4]}, std::array{a61, a62, a63, a64, a65}, 5);
  dopri_combine(5, n, S, cols, y, hh, std::array<P, 5>{k[0], k[2], k[3], k[4], k[5]}.data(),
                std::array{a71, a73, a74, a75, a76}.data(), w.ynew.data() + o);
  f(w.ynew.data() + o, w.k[6].data() + o);
}

// Per-lane sum of squares of the scaled error of the embedded 4th-order solution, columns
// [c0, c0 + cols).
void BatchedDopriIntegrator::error_norms(const LearnerBatch& b, int c0, int cols) {
  Work& w = *w_;
  const auto o = static_cast<std::size_t>(c0);
  std::array<const double*, 6> k;
  for (std::size_t j = 0; j < 6; ++j) k[j] = w.k[j == 0 ? 0 : j + 1].data() + o;  // k1, k3 .. k7
  dopri_error_sums(w.n, w.S, cols, b.x.data() + o, w.ynew.data() + o, w.hh.data() + o, k.data(), options_.atol,
                   options_.rtol, w.err.data() + o);
}

// One lane's verdict on its step: failure, acceptance (and the next step size) or rejection.
void BatchedDopriIntegrator::finish_step(LearnerBatch& b, const SegmentPlan& plan, int l, StepReport& r) {
  Work& w = *w_;
  const auto L = static_cast<std::size_t>(l);
  r.rhs_evals[L] += 6;
  ++r.steps[L];
  const double err = std::sqrt(w.err[L] / w.n);
  if (!std::isfinite(err)) {
    r.fail(l, LaneFailure::non_finite_state);
    return;
  }
  if (err <= 1.0) {
    accept(b, plan, l, err, r);
  } else {
    b.step_h[L] = w.hh[L] * std::max(0.2, 0.9 * std::pow(err, -0.2));
    r.end[L] = StepEnd::rejected;
  }
  if (++w.seg_steps[L] > options_.max_steps_per_segment)
    r.fail(l, LaneFailure::too_many_steps);
  else if (b.step_h[L] < options_.h_min * std::max(1.0, std::abs(b.t[L])))
    r.fail(l, LaneFailure::step_below_h_min, b.step_h[L]);
}

void BatchedDopriIntegrator::accept(LearnerBatch& b, const SegmentPlan& plan, int l, double err, StepReport& r) {
  Work& w = *w_;
  const auto L = static_cast<std::size_t>(l);
  const double hh = w.hh[L];
  const bool last = hh == plan.t_end[L] - b.t[L];
  for (int row = 0; row < w.n; ++row) {
    const std::size_t i = b.at(row, l);
    if (w.dense) {  // the step's start, for dense_state
      w.y0[i] = b.x[i];
      w.k1[i] = w.k[0][i];
    }
    b.x[i] = w.ynew[i];
    w.k[0][i] = w.k[6][i];  // FSAL
  }
  b.t[L] = last ? plan.t_end[L] : b.t[L] + hh;
  const double grow = err == 0.0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
  // Do not let a short final step shrink the next segment's first step.
  b.step_h[L] = last ? std::max(b.step_h[L], hh * grow) : hh * grow;
  r.end[L] = last ? StepEnd::reached_end : StepEnd::moved;
}

// The continuous extension over the lane's last accepted step (y0 -> x, length hh).
void BatchedDopriIntegrator::dense_state(int l, double theta, double* x) const {
  const Work& w = *w_;
  const double h = w.hh[static_cast<std::size_t>(l)], s1 = 1.0 - theta;
  for (int row = 0; row < w.n; ++row) {
    const std::size_t i = static_cast<std::size_t>(row) * w.S + static_cast<std::size_t>(l);
    const double y0 = w.y0[i], k1 = w.k1[i], k7 = w.k[6][i];
    const double ydiff = w.ynew[i] - y0, bspl = h * k1 - ydiff, c4 = ydiff - h * k7 - bspl;
    const double c5 = h * (d1 * k1 + d3 * w.k[2][i] + d4 * w.k[3][i] + d5 * w.k[4][i] + d6 * w.k[5][i] + d7 * k7);
    x[row] = y0 + theta * (ydiff + s1 * (bspl + theta * (c4 + s1 * c5)));
  }
}

}  // namespace hybridlearn
