#include "hybridlearn/drivers/policy_search.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <type_traits>

#include "hybridlearn/core/batch.hpp"
#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/learner.hpp"
#include "hybridlearn/drivers/chunk_loop.hpp"
#include "hybridlearn/base/rng.hpp"

namespace hybridlearn {

namespace {

// A search key: its spec, and how it reads and writes its SearchOptions member.
struct SearchKey {
  KeySpec spec;
  void (*set)(SearchOptions&, const KeyValue&);
  KeyValue (*get)(const SearchOptions&);
};

template <auto M>
SearchKey integer_key(KeySpec spec) {
  return {std::move(spec), [](SearchOptions& o, const KeyValue& v) { o.*M = static_cast<std::remove_reference_t<decltype(o.*M)>>(as_integer(v)); },
          [](const SearchOptions& o) { return KeyValue{static_cast<std::int64_t>(o.*M)}; }};
}
template <auto M>
SearchKey real_key(KeySpec spec) {
  return {std::move(spec), [](SearchOptions& o, const KeyValue& v) { o.*M = as_real(v); },
          [](const SearchOptions& o) { return KeyValue{o.*M}; }};
}
template <auto M>
SearchKey bool_key(KeySpec spec) {
  return {std::move(spec), [](SearchOptions& o, const KeyValue& v) { o.*M = as_bool(v); },
          [](const SearchOptions& o) { return KeyValue{o.*M}; }};
}

const std::vector<SearchKey>& search_keys() {
  using O = SearchOptions;
  static const std::vector<SearchKey> keys = [] {
    const O d;
    const double inf = std::numeric_limits<double>::infinity();
    return std::vector<SearchKey>{
        bool_key<&O::ceiling>(key_bool("ceiling", d.ceiling,
                                       "search each learner's ceiling too (the columns ceiling, pct_ceiling; sweeps only)")),
        integer_key<&O::population>(key_integer("population", d.population, "candidates per generation (lanes)", 2, 1 << 20)),
        integer_key<&O::generations>(key_integer("generations", d.generations, "generations of the cross-entropy method", 1, 1 << 20)),
        real_key<&O::elite_fraction>(key_real("elite_fraction", d.elite_fraction,
                                              "fraction of a generation the distributions move towards", 0, 1, true)),
        real_key<&O::smoothing>(key_real("smoothing", d.smoothing, "weight of the elite in each new distribution", 0, 1, true)),
        integer_key<&O::final_eval_hits>(key_integer("final_eval_hits", d.final_eval_hits,
                                                     "hits the finalists are measured over again", 1, inf)),
        integer_key<&O::finalists>(key_integer("finalists", d.finalists, "best candidates of all generations measured again", 1,
                                               1 << 20)),
        bool_key<&O::search_offsets>(key_bool("search_offsets", d.search_offsets,
                                              "search the boundary offsets too (false: they stay at their initial offsets)"))};
  }();
  return keys;
}

}  // namespace

const std::vector<KeySpec>& search_key_specs() {
  static const std::vector<KeySpec> specs = [] {
    std::vector<KeySpec> v;
    for (const SearchKey& k : search_keys()) v.push_back(k.spec);
    return v;
  }();
  return specs;
}

SearchOptions search_options_of(const std::vector<std::pair<std::string, KeyValue>>& keys) {
  SearchOptions o;
  for (const auto& given : keys) {
    const std::string& name = given.first;  // (clang before 16 cannot capture a structured binding)
    const KeyValue& v = given.second;
    const auto k = std::find_if(search_keys().begin(), search_keys().end(), [&](const SearchKey& s) { return s.spec.name == name; });
    if (k == search_keys().end())
      throw ValidationError(name, "not a search key (expected one of " + key_names(search_key_specs()) + ")");
    check_value(k->spec, v);
    k->set(o, v);
  }
  check_search_options(o);
  return o;
}

// The keys' ranges are the options' (one declaration); threads and chunk_lanes are not keys.
void check_search_options(const SearchOptions& o) {
  for (const SearchKey& k : search_keys()) check_value(k.spec, k.get(o));
  if (o.threads < 0) throw ValidationError("threads", "must be >= 0 (0 = all hardware threads)");
  if (o.chunk_lanes < 1) throw ValidationError("chunk_lanes", "must be at least 1");
}

std::vector<std::pair<std::string, KeyValue>> search_key_values(const SearchOptions& o) {
  std::vector<std::pair<std::string, KeyValue>> v;
  for (const SearchKey& k : search_keys()) v.emplace_back(k.spec.name, k.get(o));
  return v;
}

namespace {

// The search distributions: a categorical over E(s) per boundary state, a normal per offset.
struct Distribution {
  int states = 0, k = 0, eta = 0;
  std::vector<double> p;              // (states * k) probability of controller a at s; 0 outside E(s)
  std::vector<double> mean, sd;       // (eta)
  std::vector<double> lo, hi;         // (eta) the offsets' limits
};

Distribution initial_distribution(const LearnerBatch& one, bool search_offsets) {
  const BatchShape& sh = one.shape();
  Distribution d{sh.states(), sh.k, sh.eta, std::vector<double>(static_cast<std::size_t>(sh.pairs()), 0.0), {}, {}, {}, {}};
  for (int s = 0; s < d.states; ++s) {
    int valid = 0;
    for (int a = 0; a < d.k; ++a) valid += one.is_valid(0, s, a);
    for (int a = 0; a < d.k; ++a)
      if (one.is_valid(0, s, a)) d.p[static_cast<std::size_t>(s * d.k + a)] = 1.0 / valid;
  }
  for (int i = 0; i < d.eta; ++i) {
    const double lo = one.offset_min[one.at(i, 0)], hi = one.offset_max[one.at(i, 0)];
    d.lo.push_back(lo);
    d.hi.push_back(hi);
    d.mean.push_back(search_offsets ? 0.5 * (lo + hi) : one.offsets[one.at(i, 0)]);
    d.sd.push_back(search_offsets ? 0.25 * (hi - lo) : 0.0);
  }
  return d;
}

double normal(Rng& rng) {
  const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

PolicyCandidate sample(const Distribution& d, const std::shared_ptr<const std::vector<double>>& pref, Rng& rng) {
  PolicyCandidate c;
  c.preference = pref;
  for (int s = 0; s < d.states; ++s) {
    const double draw = rng.uniform();
    double acc = 0.0;
    int pick = -1;
    for (int a = 0; a < d.k; ++a) {
      const double q = d.p[static_cast<std::size_t>(s * d.k + a)];
      if (q <= 0.0) continue;
      pick = a;  // the last valid one if rounding leaves acc below draw
      acc += q;
      if (acc > draw) break;
    }
    c.table.push_back(pick);
  }
  for (int i = 0; i < d.eta; ++i) {
    const auto I = static_cast<std::size_t>(i);
    const double h = d.sd[I] > 0.0 ? d.mean[I] + d.sd[I] * normal(rng) : d.mean[I];
    c.offsets.push_back(std::clamp(h, d.lo[I], d.hi[I]));
  }
  return c;
}

// The candidate as the learner's frozen state: Q(s, a) = preference + 2 [a = table(s)], so the
// greedy choice is table(s), and at a corner the most preferred allowed controller.
void load_candidate(LearnerBatch& b, int lane, const PolicyCandidate& c) {
  const BatchShape& sh = b.shape();
  for (int s = 0; s < sh.states(); ++s)
    for (int a = 0; a < sh.k; ++a)
      if (b.is_valid(lane, s, a))
        b.set_q(lane, s, a, (*c.preference)[static_cast<std::size_t>(s * sh.k + a)] +
                                (a == c.table[static_cast<std::size_t>(s)] ? 2.0 : 0.0));
  for (int i = 0; i < sh.eta; ++i) b.offsets[b.at(i, lane)] = c.offsets[static_cast<std::size_t>(i)];
}

void update(Distribution& d, const std::vector<const PolicyCandidate*>& elite, double w, bool search_offsets) {
  const double n = static_cast<double>(elite.size());
  for (int s = 0; s < d.states; ++s) {
    std::vector<double> freq(static_cast<std::size_t>(d.k), 0.0);
    for (const PolicyCandidate* c : elite) freq[static_cast<std::size_t>(c->table[static_cast<std::size_t>(s)])] += 1.0 / n;
    for (int a = 0; a < d.k; ++a) {
      double& q = d.p[static_cast<std::size_t>(s * d.k + a)];
      if (q > 0.0 || freq[static_cast<std::size_t>(a)] > 0.0) q = w * freq[static_cast<std::size_t>(a)] + (1.0 - w) * q;
    }
  }
  if (!search_offsets) return;
  for (int i = 0; i < d.eta; ++i) {
    const auto I = static_cast<std::size_t>(i);
    double m = 0.0, v = 0.0;
    for (const PolicyCandidate* c : elite) m += c->offsets[I] / n;
    for (const PolicyCandidate* c : elite) v += (c->offsets[I] - m) * (c->offsets[I] - m) / n;
    d.mean[I] = w * m + (1.0 - w) * d.mean[I];
    // A floor keeps the offsets searching after the elite agree.
    d.sd[I] = std::max(w * std::sqrt(v) + (1.0 - w) * d.sd[I], 1e-3 * (d.hi[I] - d.lo[I]));
  }
}

// Keeps the `n` fittest candidates (failed ones never) of pool and batch.
void keep_fittest(std::vector<PolicyCandidate>& pool, const std::vector<PolicyCandidate>& batch, int n) {
  for (const auto& c : batch)
    if (std::isfinite(c.fitness)) pool.push_back(c);
  std::stable_sort(pool.begin(), pool.end(), [](const auto& a, const auto& b) { return a.fitness > b.fitness; });
  if (static_cast<int>(pool.size()) > n) pool.resize(static_cast<std::size_t>(n));
}

}  // namespace

std::vector<double> evaluate_policies(const LearningProblem& problem, const LearnerParams& params,
                                      const IntegratorFactory& make_integrator,
                                      const std::vector<PolicyCandidate>& candidates, const SearchOptions& o,
                                      long* hits) {
  check_search_options(o);
  const LearnerBatch one({problem}, {params}, {0});
  const int n = static_cast<int>(candidates.size()), C = o.chunk_lanes;
  std::vector<double> rates(static_cast<std::size_t>(n), -std::numeric_limits<double>::infinity());
  std::atomic<long> total{0};
  auto run_chunk = [&](int c, SegmentIntegrator& integrator) {
    const int lo = c * C, hi = std::min(n, lo + C);
    LearnerBatch b = one.clone_lanes(std::vector<int>(static_cast<std::size_t>(hi - lo), 0));
    Learner evaluator;
    for (int l = 0; l < hi - lo; ++l) {
      load_candidate(b, l, candidates[static_cast<std::size_t>(lo + l)]);
      evaluator.begin_frozen_evaluation(b, l);
    }
    integrator.run(b, evaluator);
    long h = 0;
    for (int l = 0; l < hi - lo; ++l) {
      const LaneResult& r = b.results[static_cast<std::size_t>(l)];
      if (!r.failed()) rates[static_cast<std::size_t>(lo + l)] = r.greedy_rate;
      h += b.eval_hits[static_cast<std::size_t>(l)];
    }
    total += h;
  };
  for_each_chunk((n + C - 1) / C, o.threads, make_integrator, run_chunk);
  if (hits) *hits += total.load();
  return rates;
}

SearchResult search_policy(const LearningProblem& problem, const LearnerParams& params,
                           const IntegratorFactory& make_integrator, const SearchOptions& o, std::uint64_t seed) {
  check_search_options(o);
  const LearnerBatch one({problem}, {params}, {0});
  Distribution d = initial_distribution(one, o.search_offsets);
  Rng rng(seed, RngStream::search);
  const int n_elite = std::max(1, static_cast<int>(std::lround(o.elite_fraction * o.population)));
  SearchResult res;
  std::vector<PolicyCandidate> pool;
  for (int g = 0; g < o.generations; ++g) {
    const auto pref = std::make_shared<const std::vector<double>>(d.p);
    std::vector<PolicyCandidate> gen;
    for (int c = 0; c < o.population; ++c) gen.push_back(sample(d, pref, rng));
    const std::vector<double> fit = evaluate_policies(problem, params, make_integrator, gen, o, &res.hits);
    for (std::size_t c = 0; c < gen.size(); ++c) gen[c].fitness = fit[c];
    res.evaluations += o.population;
    std::vector<const PolicyCandidate*> order;
    for (const auto& c : gen)
      if (std::isfinite(c.fitness)) order.push_back(&c);
    std::stable_sort(order.begin(), order.end(), [](auto* a, auto* b) { return a->fitness > b->fitness; });
    res.generation_best.push_back(order.empty() ? -std::numeric_limits<double>::infinity() : order.front()->fitness);
    if (static_cast<int>(order.size()) > n_elite) order.resize(static_cast<std::size_t>(n_elite));
    if (!order.empty()) update(d, order, o.smoothing, o.search_offsets);
    keep_fittest(pool, gen, o.finalists);
  }
  if (pool.empty()) throw Error("policy search: every candidate failed (see the learner's failure reasons with train)");
  LearnerParams final_params = params;
  final_params.eval_hits = o.final_eval_hits;
  const std::vector<double> final_rates = evaluate_policies(problem, final_params, make_integrator, pool, o, &res.hits);
  res.evaluations += static_cast<long>(pool.size());
  const auto best = std::max_element(final_rates.begin(), final_rates.end()) - final_rates.begin();
  res.best = pool[static_cast<std::size_t>(best)];
  res.ceiling = final_rates[static_cast<std::size_t>(best)];
  return res;
}

}  // namespace hybridlearn
