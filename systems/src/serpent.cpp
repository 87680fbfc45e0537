#include "hybridlearn/systems/serpent.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/base/rng.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace hybridlearn {
namespace {

int checked_links(int links) {
  if (links < 1) throw ValidationError("links", "the serpent needs at least 1 link, got " + std::to_string(links));
  return links;
}

Eigen::VectorXd bound(int links, double value) { return Eigen::VectorXd::Constant(checked_links(links), value); }

// Per-link parameter vector: empty means all 1; otherwise N finite entries, > 0 (or >= 0).
Eigen::VectorXd link_values(const Eigen::VectorXd& v, int links, const char* field, bool zero_ok) {
  if (v.size() == 0) return Eigen::VectorXd::Ones(links);
  if (v.size() != links)
    throw ValidationError(field, "has " + std::to_string(v.size()) + " entries, but the serpent has " +
                                     std::to_string(links) + " links");
  for (int i = 0; i < links; ++i) {
    const std::string who = "link " + std::to_string(i + 1);
    if (!std::isfinite(v[i])) throw ValidationError(field, who + " is not finite");
    if (zero_ok ? !(v[i] >= 0.0) : !(v[i] > 0.0))
      throw ValidationError(field, who + " is " + std::to_string(v[i]) + ", must be " + (zero_ok ? ">= 0" : "> 0"));
  }
  return v;
}

}  // namespace

// Every argument checks `links`: their evaluation order is unspecified, and Eigen must never see
// a negative size.
SerpentSystem::SerpentSystem(int links, kernels::SerpentDrag drag)
    : HybridSystem(checked_links(links), 4, checked_links(links), bound(links, -std::numbers::pi),
                   bound(links, std::numbers::pi)),
      drag_(drag) {}

void SerpentSystem::flow(int lanes, int stride, const double* x, const double* u, const double* params,
                         double* dx) const {
  kernels::serpent_flow(links(), drag_, lanes, stride, x, u, params, dx);
}

kernels::SerpentDrag parse_serpent_drag(std::string_view name) {
  using kernels::SerpentDrag;
  for (SerpentDrag d : {SerpentDrag::componentwise, SerpentDrag::isotropic, SerpentDrag::prose, SerpentDrag::literal})
    if (name == to_string(d)) return d;
  throw ValidationError("drag", "unknown drag reading '" + std::string(name) +
                                      "' (expected componentwise, isotropic, prose or literal)");
}

std::string_view to_string(kernels::SerpentDrag drag) {
  switch (drag) {
    case kernels::SerpentDrag::componentwise: return "componentwise";
    case kernels::SerpentDrag::isotropic: return "isotropic";
    case kernels::SerpentDrag::prose: return "prose";
    case kernels::SerpentDrag::literal: return "literal";
  }
  return "unknown";
}

LearnerParams serpent_learner_params(LearnerParams p) {
  p.reward = RewardKind::segment_integral;
  p.max_hits = 200000;
  p.corner_eps = 0.1;
  return p;
}

LearningProblem make_serpent_problem(const SerpentSetup& setup, std::uint64_t seed,
                                     std::shared_ptr<const SerpentSystem> system) {
  if (!system) throw ValidationError("system", "no serpent system given");
  const int N = setup.links;
  checked_links(N);
  if (N != system->links())
    throw ValidationError("links", "the set-up has " + std::to_string(N) + " links, but the system has " +
                                         std::to_string(system->links()));
  if (setup.controllers < 2 * N)
    throw ValidationError("controllers", "k must be at least 2 N = " + std::to_string(2 * N) +
                                               " (a positive and a negative controller for every joint), got " +
                                               std::to_string(setup.controllers));
  if (!(std::isfinite(setup.offset_min_fraction) && setup.offset_min_fraction > 0.0 &&
        setup.offset_min_fraction <= 1.0))
    throw ValidationError("offset_min_fraction", "must be in (0, 1], got " + std::to_string(setup.offset_min_fraction));
  if (!(setup.initial_offset_max > 0.0 && setup.initial_offset_max <= std::numbers::pi))
    throw ValidationError("initial_offset_max", "must be in (0, pi], got " + std::to_string(setup.initial_offset_max));
  const Eigen::VectorXd l = link_values(setup.length, N, "length", false);
  const Eigen::VectorXd m = link_values(setup.mass, N, "mass", false);
  const Eigen::VectorXd c = link_values(setup.drag_coeff, N, "drag_coeff", true);

  Rng rng(seed, RngStream::instance);
  LearningProblem p;
  p.system = system;
  // The paper's constraint "a positive and a negative controller for each element" holds by
  // construction in every library: controllers 2j and 2j+1 have component j > 0 and < 0.
  p.controllers.inputs = draw_serpent_controllers(setup.library, N, setup.controllers, rng);
  p.boundaries = BoundarySet::axis_aligned(system->lower(), system->upper(), setup.offset_min_fraction);
  if (setup.random_offsets)
    for (int i = 0; i < p.boundaries.size(); ++i)
      p.boundaries.offsets[i] = std::max(p.boundaries.offset_min[i], rng.uniform(0.0, setup.initial_offset_max));
  p.initial_state = Eigen::VectorXd::Zero(system->n_state());
  p.params.resize(3 * N);
  p.params << l, m, c;
  return p;
}

// ---- the registry entry -----------------------------------------------------------------------

namespace {
KeySpec initial_offset_max_key() {
  KeySpec k = key_real("initial_offset_max", SerpentSetup{}.initial_offset_max,
                       "with random_offsets: initial offsets uniform in (0, this); pi gives the rows measured before it was a key", 0, std::numbers::pi,
                       true, false);
  k.default_text = "pi/2";
  return k;
}

SystemBuild build_serpent(const SystemKeys& k, SystemCache& cache) {
  SerpentSetup setup;
  setup.links = k.count("links");
  setup.controllers = k.has("controllers") ? k.count("controllers") : 21 * setup.links;
  setup.offset_min_fraction = k.real("offset_min_fraction");
  setup.random_offsets = k.boolean("random_offsets");
  setup.initial_offset_max = k.real("initial_offset_max");
  setup.library = parse_serpent_library(k.choice("library"));
  setup.length = Eigen::VectorXd::Constant(setup.links, k.real("length"));
  setup.mass = Eigen::VectorXd::Constant(setup.links, k.real("mass"));
  setup.drag_coeff = Eigen::VectorXd::Constant(setup.links, k.real("drag_coeff"));
  const std::string& drag = k.choice("drag");
  const kernels::SerpentDrag reading = parse_serpent_drag(drag);
  auto sys = cached_system<SerpentSystem>(cache, "serpent/" + std::to_string(setup.links) + "/" + drag, [&] {
    return std::make_shared<const SerpentSystem>(setup.links, reading);
  });
  SystemBuild b;
  b.system = sys;
  b.make_problem = [setup, sys](std::uint64_t seed) { return make_serpent_problem(setup, seed, sys); };
  b.shape_key = "serpent/" + std::to_string(setup.links) + "/" + std::to_string(setup.controllers) + "/" + drag;
  b.summary = "links=" + std::to_string(setup.links) + " eta=" + std::to_string(2 * setup.links) +
              " k=" + std::to_string(setup.controllers) + " drag=" + drag +
              " library=" + k.choice("library");
  b.learner_defaults = serpent_learner_params;
  b.default_integrator = "dopri";
  b.default_mode = "steady";  // the best learner measured on it (docs/reproduction.md, "The serpent")
  if (setup.library == SerpentLibrary::wave) {
    b.not_learnable_key = "library";
    b.not_learnable_why =
        "'wave' cannot be learned: every wave controller moves all joints at once, so where several joints are near "
        "their boundaries no controller of the library is inward at all of them, and the learner falls into a Zeno "
        "trap (a zero-duration segment; 3 of 4 learners within 4e4 hits, docs/systems.md). search and simulate still "
        "take it";
  }
  return b;
}
}  // namespace

namespace {
// A per-link list: empty = 1 for every link, one value = that value for every link, else N values.
Eigen::VectorXd per_link(const ReplayLists& lists, const std::string& key, int n) {
  const auto it = lists.find(key);
  const std::vector<double> v = it == lists.end() ? std::vector<double>{} : it->second;
  const bool zero_ok = key == "coeff";  // no drag on a link is allowed; no length or mass is not
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]) || (zero_ok ? v[i] < 0.0 : v[i] <= 0.0))
      throw ValidationError(key, "value " + std::to_string(i + 1) + " is " + std::to_string(v[i]) + ", must be finite and " +
                                     (zero_ok ? ">= 0" : "> 0"));
  if (v.empty()) return Eigen::VectorXd::Ones(n);
  if (v.size() == 1) return Eigen::VectorXd::Constant(n, v[0]);
  if (static_cast<int>(v.size()) != n)
    throw ValidationError(key, "needs 1 or N = " + std::to_string(n) + " values, got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
}

// simulate's world: the 2N boundaries at +-pi, the links' parameters from the lists.
LearningProblem serpent_replay_world(std::shared_ptr<const HybridSystem> system, const ReplayLists& lists) {
  LearningProblem p;
  const int m = system->n_input();
  p.boundaries = BoundarySet::axis_aligned(system->lower(), system->upper(), 0.0);
  p.params.resize(3 * m);
  p.params << per_link(lists, "length", m), per_link(lists, "mass", m), per_link(lists, "coeff", m);
  p.initial_state = Eigen::VectorXd::Zero(system->n_state());
  p.system = std::move(system);
  return p;
}

ReplayDescriptor serpent_replay() {
  return {{"links", "drag"},
          {{"length", "link lengths l_i (one value for all, or N)"},
           {"mass", "link masses m_i (one value for all, or N)"},
           {"coeff", "fin constants c_i (one value for all, or N)"}},
          serpent_replay_world,
          false,
          {"x", "y", "x_dot", "y_dot"}};
}
}  // namespace

HYBRIDLEARN_BUILT_IN_SYSTEM(serpent, 2) {
  static const SystemDescriptor d = [] {
    KeySpec controllers{"controllers", KeyType::integer, 1, 2147483647.0};
    controllers.default_text = "21 x links";
    controllers.doc = "primitive controllers k (>= 2 links)";
    SystemDescriptor made{
        "serpent",
        "the N-link swimming serpent (Fig. 5): joint angles x_I, eta = 2N axis-aligned boundaries, reward the forward speed",
        {key_integer("links", SerpentSetup{}.links, "links N (eta = 2N)", 1),
         controllers,
         key_choice("drag", {"componentwise", "isotropic", "prose", "literal"}, "componentwise",
                    "reading of the fin drag (13) (docs/systems.md)"),
         key_choice("library", {"random", "pairs", "wave", "sparse"}, "random",
                    "primitive controller library (docs/systems.md, Controller libraries)"),
         key_real("offset_min_fraction", SerpentSetup{}.offset_min_fraction,
                  "boundaries stay at least this fraction of pi from the centre", 0, 1, true, false),
         key_bool("random_offsets", SerpentSetup{}.random_offsets,
                  "initial offsets uniform in (0, initial_offset_max); false: at +-pi"),
         initial_offset_max_key(),
         key_real("length", 1.0, "link length l_i, every link", 0, std::numeric_limits<double>::infinity(), true),
         key_real("mass", 1.0, "link mass m_i, every link", 0, std::numeric_limits<double>::infinity(), true),
         key_real("drag_coeff", 1.0, "fin constant c_i, every link", 0, std::numeric_limits<double>::infinity())},
        build_serpent};
    made.replay = serpent_replay();
    return made;
  }();
  return d;
}

}  // namespace hybridlearn
