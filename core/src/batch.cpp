#include "hybridlearn/core/batch.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

namespace {

// Population variance of the W values of a ring (the order of the ring does not matter).
double ring_variance(const double* first, std::size_t step, int W) {
  double mean = 0.0;
  for (int w = 0; w < W; ++w) mean += first[static_cast<std::size_t>(w) * step];
  mean /= W;
  double v = 0.0;
  for (int w = 0; w < W; ++w) {
    const double d = first[static_cast<std::size_t>(w) * step] - mean;
    v += d * d;
  }
  return v / W;
}

// FNV-1a over the bytes of a lane's problem as loaded: a save file names the problem it belongs to.
std::uint64_t fingerprint(const LearningProblem& p) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto add = [&h](const double* v, Eigen::Index n) {
    const auto* c = reinterpret_cast<const unsigned char*>(v);
    for (std::size_t i = 0; i < static_cast<std::size_t>(n) * sizeof(double); ++i) h = (h ^ c[i]) * 0x100000001b3ull;
  };
  const BoundarySet& bs = p.boundaries;
  for (const Eigen::MatrixXd* m : {&bs.normals, &p.controllers.inputs}) add(m->data(), m->size());
  for (const Eigen::VectorXd* v : {&bs.centre, &bs.offsets, &bs.offset_min, &bs.offset_max, &p.initial_state, &p.params})
    add(v->data(), v->size());
  return h;
}

// The dimensions every lane shares, from the first problem and the longest windows asked for.
BatchShape batch_shape(const HybridSystem& s, const LearningProblem& first, const std::vector<LearnerParams>& params) {
  BatchShape shape;
  shape.n_internal = s.n_internal();
  shape.n_external = s.n_external();
  shape.n_input = s.n_input();
  shape.n_params = s.n_params();
  shape.eta = first.boundaries.size();
  shape.k = first.controllers.size();
  shape.window = params.front().sigma_n2;
  for (const LearnerParams& p : params) shape.keeps_best = shape.keeps_best || p.keep_best;
  int period = 0;
  for (const auto& p : params) period = std::max(period, p.max_cycle_period ? p.max_cycle_period : 2 * shape.eta);
  shape.period = period;
  int window = 2;
  for (const auto& p : params) window = std::max(window, p.converge_window);
  // Cycle tuning checks that a measured window repeats the cycle: it needs measure + 1 cycles of codes.
  for (const auto& p : params)
    if (tuning_enabled(p)) window = std::max(window, (p.tune_measure_cycles + 1) * period);
  shape.cycle_window = window;
  return shape;
}

}  // namespace

void gather_lanes(const double* src, int rows, int stride, std::span<const int> lanes, int columns, double* dst) {
  const int n = static_cast<int>(lanes.size());
  // Column by column: each source lane is looked up once (the padding repeats the last lane).
  for (int c = 0; c < columns; ++c) {
    const auto lane = static_cast<std::size_t>(lanes[static_cast<std::size_t>(std::min(c, n - 1))]);
    for (int r = 0; r < rows; ++r)
      dst[static_cast<std::size_t>(r) * columns + c] = src[static_cast<std::size_t>(r) * stride + lane];
  }
}

LearnerBatch::LearnerBatch(const std::vector<LearningProblem>& problems, const std::vector<LearnerParams>& params,
                           const std::vector<std::uint64_t>& seeds)
    : params_(params) {
  if (problems.empty()) throw ValidationError("batch", "needs at least one learner");
  if (params.size() != problems.size() || seeds.size() != problems.size())
    throw ValidationError("batch", "problems, params and seeds must have one entry per learner");
  system_ = problems.front().system;
  if (!system_) throw LearnerError(0, "", "has no system");
  lanes_ = static_cast<int>(problems.size());
  stride_ = batch_stride(lanes_);
  shape_ = batch_shape(*system_, problems.front(), params);
  const std::vector<ValidSets> valid_sets = validate_lanes(problems, params);
  allocate_buffers();
  results.assign(static_cast<std::size_t>(lanes_), LaneResult{});
  find_axis_aligned_faces(problems);  // before the lanes: their flight caches need it
  for (int l = 0; l < lanes_; ++l)
    load_lane(l, problems[static_cast<std::size_t>(l)], valid_sets[static_cast<std::size_t>(l)],
              seeds[static_cast<std::size_t>(l)]);
}

int batch_stride(int lanes) {
  const int s = padded_lanes(lanes);
  return s % kAliasLanes == 0 ? s + kLanePad : s;
}

namespace {
// Copies one lane's `rows` rows of a buffer between batches of strides sS and dS, or, for a
// lane-major buffer (HYBRIDLEARN_LANE_MAJOR_BUFFERS), its one block of `rows` values.
template <class T>
void copy_lane(AlignedVector<T>& dst, int dS, int dl, const AlignedVector<T>& src, int sS, int sl, std::size_t rows,
               bool lane_major) {
  if (lane_major) {
    if (rows > 0)  // (best_q has no rows without keep_best: no element to take the address of)
      std::copy_n(src.data() + LearnerBatch::lane_at(0, sl, rows), rows, dst.data() + LearnerBatch::lane_at(0, dl, rows));
    return;
  }
  for (std::size_t r = 0; r < rows; ++r)
    dst[r * static_cast<std::size_t>(dS) + static_cast<std::size_t>(dl)] = src[r * static_cast<std::size_t>(sS) + static_cast<std::size_t>(sl)];
}
}  // namespace

LearnerBatch::LearnerBatch(const LearnerBatch& src, std::span<const int> lanes)
    : lanes_(static_cast<int>(lanes.size())),
      stride_(batch_stride(lanes_)),
      shape_(src.shape_),
      system_(src.system_),
      axis_index_(src.axis_index_),
      axis_sign_(src.axis_sign_) {
  if (lanes.empty()) throw ValidationError("batch", "needs at least one learner");
  for (int l : lanes) params_.push_back(src.params(l));
  allocate_buffers();
  results.assign(static_cast<std::size_t>(lanes_), LaneResult{});
  const BatchShape& s = shape_;  // the lists' `rows` expressions read it
  for (int c = 0; c < lanes_; ++c) {
    const int l = lanes[static_cast<std::size_t>(c)];
    results[static_cast<std::size_t>(c)] = src.results[static_cast<std::size_t>(l)];
#define HYBRIDLEARN_COPY_LANE(name, type, rows, init, role, doc) \
  copy_lane(name, stride_, c, src.name, src.stride_, l, static_cast<std::size_t>(rows), false);
#define HYBRIDLEARN_COPY_LANE_MAJOR(name, type, rows, init, role, doc) \
  copy_lane(name, stride_, c, src.name, src.stride_, l, static_cast<std::size_t>(rows), true);
#define HYBRIDLEARN_COPY_TUNE_LANE(name, type, rows, init, role, doc) \
  copy_lane(tune.name, stride_, c, src.tune.name, src.stride_, l, static_cast<std::size_t>(rows), false);
    HYBRIDLEARN_BATCH_BUFFERS(HYBRIDLEARN_COPY_LANE)
    HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_COPY_LANE_MAJOR)
    HYBRIDLEARN_TUNE_BUFFERS(HYBRIDLEARN_COPY_TUNE_LANE)
#undef HYBRIDLEARN_COPY_LANE
#undef HYBRIDLEARN_COPY_LANE_MAJOR
#undef HYBRIDLEARN_COPY_TUNE_LANE
  }
}

bool LearnerBatch::is_lane_major(std::string_view name) noexcept {
#define HYBRIDLEARN_NAME_IS(n, type, rows, init, role, doc) || name == #n
  return false HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_NAME_IS);
#undef HYBRIDLEARN_NAME_IS
}

LearnerBatch LearnerBatch::clone_lanes(std::span<const int> lanes) const { return LearnerBatch(*this, lanes); }

void LearnerBatch::assign_lane(int dst, int src) {
  auto copy = [&](auto& buf, std::string_view name) {
    if (name == "rng" || name == "group" || name == "steps" || name == "rhs_evals") return;
    copy_lane(buf, stride_, dst, buf, stride_, src, rows_of(name, buf), is_lane_major(name));
  };
#define HYBRIDLEARN_COPY_WITHIN(name, type, rows, init, role, doc) copy(name, #name);
#define HYBRIDLEARN_COPY_TUNE_WITHIN(name, type, rows, init, role, doc) copy(tune.name, "tune." #name);
  HYBRIDLEARN_BATCH_BUFFERS(HYBRIDLEARN_COPY_WITHIN)
  HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_COPY_WITHIN)
  HYBRIDLEARN_TUNE_BUFFERS(HYBRIDLEARN_COPY_TUNE_WITHIN)
#undef HYBRIDLEARN_COPY_WITHIN
#undef HYBRIDLEARN_COPY_TUNE_WITHIN
}

// Validates each lane's parameters and problem against the batch's shape and returns its E(beta);
// errors name "learner <i>: ...".
std::vector<ValidSets> LearnerBatch::validate_lanes(const std::vector<LearningProblem>& problems,
                                                    const std::vector<LearnerParams>& params) const {
  std::vector<ValidSets> valid_sets;
  valid_sets.reserve(problems.size());
  for (int l = 0; l < lanes_; ++l) {
    const auto& p = problems[static_cast<std::size_t>(l)];
    const LearnerParams& lp = params[static_cast<std::size_t>(l)];
    try {
      validate_params(lp);
      if (p.system != system_) throw ValidationError("system", "every learner of a batch must share one system object");
      valid_sets.push_back(validate_problem(p));
      check_params_fit(*system_, lp);
    } catch (const ValidationError& e) {
      throw LearnerError(l, e.culprit(), e.reason());
    }
    if (p.boundaries.size() != shape_.eta || p.controllers.size() != shape_.k)
      throw LearnerError(l, "", "every learner of a batch needs the same eta and k");
    if (lp.sigma_n2 != shape_.window) throw LearnerError(l, "sigma_n2", "every learner of a batch needs the same window length");
  }
  return valid_sets;
}

void LearnerBatch::allocate_buffers() {
  const BatchShape& s = shape_;
  const auto S = static_cast<std::size_t>(stride_);
#define HYBRIDLEARN_ALLOCATE(name, type, rows, init, role, doc) name.assign(static_cast<std::size_t>(rows) * S, init);
  HYBRIDLEARN_BATCH_BUFFERS(HYBRIDLEARN_ALLOCATE)
  const auto B = static_cast<std::size_t>(lanes_);  // lane-major: the lanes only, no padding
#define HYBRIDLEARN_ALLOCATE_LANE_MAJOR(name, type, rows, init, role, doc) name.assign(static_cast<std::size_t>(rows) * B, init);
  HYBRIDLEARN_LANE_MAJOR_BUFFERS(HYBRIDLEARN_ALLOCATE_LANE_MAJOR)
#undef HYBRIDLEARN_ALLOCATE_LANE_MAJOR
  TuneBuffers& tb = tune;
#define HYBRIDLEARN_ALLOCATE_TUNE(name, type, rows, init, role, doc) tb.name.assign(static_cast<std::size_t>(rows) * S, init);
  HYBRIDLEARN_TUNE_BUFFERS(HYBRIDLEARN_ALLOCATE_TUNE)
#undef HYBRIDLEARN_ALLOCATE
#undef HYBRIDLEARN_ALLOCATE_TUNE
}

// Axis-aligned boundaries shared by every lane? Then guards cost O(eta) (axis_index).
void LearnerBatch::find_axis_aligned_faces(const std::vector<LearningProblem>& problems) {
  const Eigen::MatrixXd& N0 = problems.front().boundaries.normals;
  bool axis = true;
  for (const auto& p : problems) axis = axis && p.boundaries.normals == N0;
  for (const auto& p : params_) axis = axis && !p.learn_orientation;  // normals will change per lane
  std::vector<int> idx(static_cast<std::size_t>(shape_.eta), -1);
  std::vector<double> sgn(static_cast<std::size_t>(shape_.eta), 0.0);
  for (int i = 0; i < shape_.eta && axis; ++i) {
    const AxisFace face = axis_face(N0, i);
    idx[static_cast<std::size_t>(i)] = face.axis;
    sgn[static_cast<std::size_t>(i)] = face.sign;
    axis = face.axis >= 0;
  }
  if (axis) {
    axis_index_ = std::move(idx);
    axis_sign_ = std::move(sgn);
  }
}

void LearnerBatch::load_lane(int l, const LearningProblem& p, const ValidSets& vs, std::uint64_t seed) {
  const int nI = shape_.n_internal, m = shape_.n_input, eta = shape_.eta, k = shape_.k;
  for (int j = 0; j < shape_.n_internal + shape_.n_external; ++j) x[at(j, l)] = p.initial_state[j];
  x[at(shape_.n_internal + shape_.n_external, l)] = 0.0;
  for (int j = 0; j < shape_.n_params; ++j) sys_params[at(j, l)] = p.params[j];
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < m; ++j) controllers[ctrl_at(a, j, l)] = p.controllers.inputs(a, j);
  for (int i = 0; i < eta; ++i) {
    for (int j = 0; j < nI; ++j) normals[at(i * nI + j, l)] = p.boundaries.normals(i, j);
    offsets[at(i, l)] = p.boundaries.offsets[i];
    offset_min[at(i, l)] = p.boundaries.offset_min[i];
    offset_max[at(i, l)] = p.boundaries.offset_max[i];
  }
  for (int j = 0; j < nI; ++j) centre[at(j, l)] = p.boundaries.centre[j];
  problem_id[static_cast<std::size_t>(l)] = fingerprint(p);
  group[static_cast<std::size_t>(l)] = l;  // alone; the trainer groups the lanes of a learner with lanes > 1
  // E(beta) as validated; for f_I = u rebuild_caches recomputes it from the buffers just written.
  const int words = shape_.words();
  for (int s = 0; s <= eta; ++s)
    for (int a = 0; a < k; ++a)
      if (vs.valid(s, a)) valid_bits[at(s * words + a / 64, l)] |= std::uint64_t{1} << (a % 64);
  const double width = (p.system->upper() - p.system->lower()).maxCoeff();
  corner_eps[static_cast<std::size_t>(l)] = params_[static_cast<std::size_t>(l)].corner_eps * width;
  const RngState r = rng_seed(seed, RngStream::learner);
  for (int w = 0; w < 4; ++w) rng[at(w, l)] = r.s[w];
  phase[static_cast<std::size_t>(l)] = LanePhase::learning;
  results[static_cast<std::size_t>(l)].seed = seed;
  rebuild_caches(l);
}

int LearnerBatch::active_count() const noexcept {
  int c = 0;
  for (int l = 0; l < lanes_; ++l) c += active(l) ? 1 : 0;
  return c;
}

void LearnerBatch::fill_result(int lane) {
  const auto L = static_cast<std::size_t>(lane);
  LaneResult& r = results[L];
  r.periodic = converged_at[L] >= 0;
  r.periodic_iterations = converged_at[L];
  r.learning_hits = hits[L];
  r.explore_hits = explore_hits[L];
  r.sim_time = t[L];
  r.integrator_steps = steps[L];
  r.rhs_evals = rhs_evals[L];
  r.corner_fallbacks = corner_fallbacks[L];
  r.tune_trials = tune.trials[L];
  r.tune_accepted = tune.accepted[L];
  r.tune_rate = tune.base[L];
  r.tune_start = tune.start[L];
  r.steady = steady_at[L] >= 0;
  r.steady_iterations = steady_at[L];
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.best_window_rate = std::isfinite(best_window[L]) ? best_window[L] : nan;
  r.low_window_after_steady = std::isfinite(low_after_steady[L]) ? low_after_steady[L] : nan;
}

void LearnerBatch::fail_lane(int lane, std::string reason) {
  fill_result(lane);
  auto& r = results[static_cast<std::size_t>(lane)];
  r.status = LearnerStatus::failed;
  r.failure = std::move(reason);
  phase[static_cast<std::size_t>(lane)] = LanePhase::failed;
}

// ---- Q and its caches ----

// V(s) and its argmax (lowest index on ties) from Q, over the bits of E(s).
void LearnerBatch::rescan_value(int lane, int s) {
  const int k = shape_.k, words = shape_.words();
  double best = -std::numeric_limits<double>::infinity();
  int arg = -1;
  for (int w = 0; w < words; ++w)
    for (std::uint64_t bits = valid_bits[at(s * words + w, lane)]; bits; bits &= bits - 1) {
      const int a = w * 64 + __builtin_ctzll(bits);
      if (q[pair_at(s * k + a, lane)] > best) {
        best = q[pair_at(s * k + a, lane)];
        arg = a;
      }
    }
  vmax[at(s, lane)] = best;
  varg[at(s, lane)] = arg;
}

void LearnerBatch::set_q(int lane, int s, int a, double value) {
  q[pair_at(s * shape_.k + a, lane)] = value;
  if (!is_valid(lane, s, a)) return;  // outside E(s): V(s) does not see it
  double& vm = vmax[at(s, lane)];
  std::int32_t& va = varg[at(s, lane)];
  if (value > vm || (value == vm && a < va)) {
    vm = value;
    va = a;
  } else if (a == va) {
    rescan_value(lane, s);  // the argmax fell: another pair may now be the best
  }
}

void LearnerBatch::learn_q(int lane, int s, int a, double value) {
  const int W = shape_.window, pair = s * shape_.k + a;
  const std::int32_t cnt = q_count[pair_at(pair, lane)]++;
  set_q(lane, s, a, value);
  q_hist[hist_at(pair, cnt % W, lane)] = value;
  if (cnt + 1 == W && is_valid(lane, s, a)) --undertried[at(s, lane)];
  const std::int32_t vc = v_count[at(s, lane)]++;
  v_hist[at(s * W + vc % W, lane)] = vmax[at(s, lane)];
}

double LearnerBatch::pair_variance(int lane, int s, int a) const {
  const int W = shape_.window, pair = s * shape_.k + a;
  if (q_count[pair_at(pair, lane)] < W) return params(lane).sigma_inf2;
  return ring_variance(&q_hist[hist_at(pair, 0, lane)], 1, W);
}

double LearnerBatch::value_variance(int lane, int s) const {
  const int W = shape_.window;
  if (undertried[at(s, lane)] > 0 || v_count[at(s, lane)] < W) return params(lane).sigma_inf2;
  return ring_variance(&v_hist[at(s * W, lane)], static_cast<std::size_t>(stride_), W);
}

bool face_controllers(const LearnerBatch& b, int lane, int face, std::uint64_t* inward, std::uint64_t* away,
                      std::size_t bits_stride) {
  const BatchShape& sh = b.shape();
  const int nI = sh.n_internal, words = sh.words();
  for (int w = 0; w < words; ++w) {
    inward[static_cast<std::size_t>(w) * bits_stride] = 0;
    if (away) away[static_cast<std::size_t>(w) * bits_stride] = 0;
  }
  bool any = false;
  // Axis-aligned faces (axis_index: d_i = +-e_j): the dot is that one product, the same sign as
  // the full sum (whose other terms are +-0), in O(k) instead of O(k n_I).
  const bool axis = !b.axis_index().empty();
  const int only = axis ? b.axis_index()[static_cast<std::size_t>(face)] : -1;
  for (int a = 0; a < sh.k; ++a) {
    double dot = 0.0;
    if (axis)
      dot = b.axis_sign()[static_cast<std::size_t>(face)] * b.controllers[b.ctrl_at(a, only, lane)];
    else
      for (int j = 0; j < nI; ++j) dot += b.normals[b.at(face * nI + j, lane)] * b.controllers[b.ctrl_at(a, j, lane)];
    const std::size_t w = static_cast<std::size_t>(a / 64) * bits_stride;
    const std::uint64_t bit = std::uint64_t{1} << (a % 64);
    if (dot < 0.0) {
      inward[w] |= bit;
      any = true;
    }
    if (away && dot <= 0.0) away[w] |= bit;
  }
  return any;
}

bool inward_controllers(const LearnerBatch& b, int lane, int face, std::uint64_t* bits, std::size_t bits_stride) {
  return face_controllers(b, lane, face, bits, nullptr, bits_stride);
}

// The lane's flight_recip block and flight_exact bits (core/flights.hpp): reciprocals only where
// a float holds 1/u to 2^-24 relative, exact flights for controllers with any other component.
void LearnerBatch::rebuild_flight_cache(int lane) {
  const int k = shape_.k, m = shape_.n_input, words = shape_.words();
  float* r = &flight_recip[static_cast<std::size_t>(lane) * static_cast<std::size_t>(k) * static_cast<std::size_t>(m)];
  for (int w = 0; w < words; ++w) flight_exact[at(w, lane)] = 0;
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < m; ++j) {
      const double u = controllers[ctrl_at(a, j, lane)];
      const bool fits = std::abs(u) >= 1e-30 && std::abs(u) <= 1e30;
      // NaN where there is no reciprocal to use: the estimate's `v < t` then ignores the axis.
      r[static_cast<std::size_t>(j) * k + a] = fits ? static_cast<float>(1.0 / u) : std::numeric_limits<float>::quiet_NaN();
      if (!fits && u != 0.0) flight_exact[at(a / 64, lane)] |= std::uint64_t{1} << (a % 64);
    }
}

bool LearnerBatch::rebuild_caches(int lane) {
  const int k = shape_.k, W = shape_.window, words = shape_.words();
  const auto S = static_cast<std::size_t>(stride_);
  bool all = true;
  if (system_->internal_rate_is_input()) {
    for (int i = 0; i < shape_.eta; ++i) {
      all = face_controllers(*this, lane, i, &inward_bits[at(i * words, lane)], &away_bits[at(i * words, lane)], S) && all;
      for (int w = 0; w < words; ++w) valid_bits[at((i + 1) * words + w, lane)] = inward_bits[at(i * words + w, lane)];
    }
    if (!axis_index_.empty()) rebuild_flight_cache(lane);
  }
  for (int s = 0; s <= shape_.eta; ++s) {
    int under = 0;
    for (int a = 0; a < k; ++a) {
      if (is_valid(lane, s, a) && q_count[pair_at(s * k + a, lane)] < W) ++under;
    }
    undertried[at(s, lane)] = under;
    rescan_value(lane, s);
  }
  return all;
}

}  // namespace hybridlearn
