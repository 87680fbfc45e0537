#include "hybridlearn/integrators/factory.hpp"

#include <limits>
#include <memory>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/integrators/analytic.hpp"
#include "hybridlearn/integrators/cvode_integrator.hpp"
#include "hybridlearn/integrators/dopri.hpp"

namespace hybridlearn {

namespace {

// An adaptive integrator's factory: its options with the spec's tolerances (0: its defaults).
template <class Integrator, class Options>
IntegratorFactory with_tolerances(const IntegratorSpec& spec) {
  Options o;
  if (spec.rtol > 0) o.rtol = spec.rtol;
  if (spec.atol > 0) o.atol = spec.atol;
  return [o] { return std::make_unique<Integrator>(o); };
}

// The integrators, each once: its name and how a factory is made from a spec.
struct IntegratorEntry {
  const char* name;
  IntegratorFactory (*make)(const IntegratorSpec&);
};

const std::vector<IntegratorEntry>& integrators() {
  static const std::vector<IntegratorEntry> list = {
      {"analytic", [](const IntegratorSpec&) -> IntegratorFactory { return [] { return std::make_unique<AnalyticIntegrator>(); }; }},
      {"dopri", with_tolerances<BatchedDopriIntegrator, DopriOptions>},
      {"cvode", with_tolerances<CvodeIntegrator, CvodeOptions>},
  };
  return list;
}

}  // namespace

const std::vector<KeySpec>& integrator_keys() {
  static const std::vector<KeySpec> keys = [] {
    KeySpec name{"name", KeyType::choice};
    for (const IntegratorEntry& e : integrators()) name.choices.emplace_back(e.name);
    name.default_text = "the system's (analytic for Brockett, else dopri)";
    name.doc = "exact segments (closed-form flows), batched Dormand-Prince, or SUNDIALS CVODE";
    KeySpec rtol{"rtol", KeyType::real, 0, std::numeric_limits<double>::infinity(), true};
    rtol.default_text = "1e-6 dopri, 1e-8 cvode";
    rtol.doc = "relative tolerance";
    KeySpec atol = rtol;
    atol.name = "atol";
    atol.default_text = "1e-9 dopri, 1e-10 cvode";
    atol.doc = "absolute tolerance";
    return std::vector<KeySpec>{name, rtol, atol};
  }();
  return keys;
}

void check_integrator(const IntegratorSpec& spec, const HybridSystem& system) {
  check_value(integrator_keys()[0], KeyValue{spec.name});
  // 0 stands for "the integrator's default" only when the key was not given; a given value is checked.
  if (spec.rtol != 0) check_value(integrator_keys()[1], KeyValue{spec.rtol});
  if (spec.atol != 0) check_value(integrator_keys()[2], KeyValue{spec.atol});
  if (spec.name == "analytic" && !system.has_closed_form())
    throw ValidationError("name", "the analytic integrator needs a closed-form flow; system '" + std::string(system.name()) +
                                      "' has none (use dopri or cvode)");
}

IntegratorFactory make_integrator_factory(const IntegratorSpec& spec) {
  for (const IntegratorEntry& e : integrators())
    if (spec.name == e.name) return e.make(spec);
  check_value(integrator_keys()[0], KeyValue{spec.name});  // throws, naming the choices
  throw ValidationError("name", "unknown integrator '" + spec.name + "'");
}

}  // namespace hybridlearn
