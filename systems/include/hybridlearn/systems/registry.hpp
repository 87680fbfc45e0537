#pragma once
// The system registry: every system a user can name (`train --system`, a sweep's [system] name,
// `simulate`, `robot-emulator --plant`) is one SystemDescriptor, declared beside the system in its
// own file (systems/src/<name>.cpp). A descriptor holds the system's typed keys (the "system"
// section of the parameter schema) and a build function that returns the constant system, a
// problem factory for a seed, the system's learner defaults and its default integrator.
// docs/systems.md ("Adding a system") says how to add one; examples/custom_system registers one.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hybridlearn/core/hybrid_system.hpp"
#include "hybridlearn/core/learner_params.hpp"
#include "hybridlearn/core/problem.hpp"
#include "hybridlearn/core/schema.hpp"

namespace hybridlearn {

struct SystemDescriptor;

// The values of one system's keys, each checked against the descriptor's KeySpec; a key that was
// not given reads as its default_value (a key without one must be read with has() first).
class SystemKeys {
 public:
  // Throws ValidationError(key, ...) for a key the system does not have or a bad value.
  SystemKeys(const SystemDescriptor& system, std::map<std::string, KeyValue> given);
  bool has(const std::string& key) const { return given_.count(key) > 0; }
  std::int64_t integer(const std::string& key) const { return as_integer(value(key)); }
  int count(const std::string& key) const;  // an integer key that must fit an int
  double real(const std::string& key) const { return as_real(value(key)); }
  bool boolean(const std::string& key) const { return as_bool(value(key)); }
  const std::string& choice(const std::string& key) const { return as_choice(value(key)); }
  const KeyValue& value(const std::string& key) const;

 private:
  const SystemDescriptor* system_;
  std::map<std::string, KeyValue> given_;
};

// Equal systems are built once, so that their learners can share a batch (one system object).
using SystemCache = std::map<std::string, std::shared_ptr<const HybridSystem>>;

// train also prints a rate in a unit that reads better (the scooter: m/s, also as cm/s).
struct RateDisplay {
  std::string unit, shown_unit;  // "m/s", "cm/s"
  double scale = 0.0;            // shown = scale x rate; 0: rates are printed as they are
};

struct SystemBuild {
  std::shared_ptr<const HybridSystem> system;
  std::function<LearningProblem(std::uint64_t seed)> make_problem;  // thread-safe
  std::string shape_key;        // learners of builds with equal keys may share a batch
  std::string summary;          // the shape in words for train's header ("eta=4 k=32")
  LearnerDefaults learner_defaults = nullptr;  // applied after the mode, before explicit keys
  std::string default_integrator = "dopri";
  std::string default_mode = "value";  // the learner mode when none is given (the serpent's: steady)
  RateDisplay rate_display{};
  // Set when learners cannot run on this build (a policy search or a replay still can): the key
  // to blame ("library") and why. train and sweeps refuse it by that name.
  std::string not_learnable_key, not_learnable_why;
};

// A replay's list keys (the serpent's per-link length, mass, coeff): one value means every link.
using ReplayLists = std::map<std::string, std::vector<double>>;

// How `hybridlearn simulate` (and Python's simulate) replays a recorded controller sequence on
// the system (sweep/replay.hpp): the controls run in a fixed world whose boundaries never move.
struct ReplayDescriptor {
  std::vector<std::string> system_keys;  // the system's keys that shape what is replayed (serpent: links, drag)
  std::vector<std::pair<std::string, std::string>> lists;  // the replay's own keys, lists of reals: name, doc
  // The world minus its controllers: boundaries (at their offset_max, unless simulate's
  // `offsets`), parameters, initial state. Throws ValidationError naming a list key.
  std::function<LearningProblem(std::shared_ptr<const HybridSystem> system, const ReplayLists& lists)> world;
  // What simulate prints after seg,t: columns.size() state rows from row 0 (prints_internal)
  // or from x_E's first row, under these names.
  bool prints_internal = false;
  std::vector<std::string> columns;
};

struct SystemDescriptor {
  std::string name;  // "brockett"
  std::string doc;   // one line
  std::vector<KeySpec> keys;
  // A closure, so that a system defined at run time (a Python one, python/py_system.cpp) can
  // carry its callables.
  std::function<SystemBuild(const SystemKeys& keys, SystemCache& cache)> build;
  ReplayDescriptor replay{};  // replay.world null: simulate cannot replay on this system
};

// Every registered system: the built-in ones (Brockett, the serpent, the scooter), then those
// added with register_system, in that order.
const std::vector<SystemDescriptor>& system_registry();
// Throws ValidationError("name", "unknown system 'x' (available: ...)").
const SystemDescriptor& find_system(const std::string& name);
// Adds a system (call before any sweep or train names it; not thread-safe). Throws
// ValidationError("name", ...) when the name is empty or taken (by a built-in system, or by an
// added one unless `replace`: then the added one is replaced, as a notebook re-running a cell
// expects).
void register_system(SystemDescriptor descriptor, bool replace = false);

// Builds `cache[key]` once with make(); a build function's way to share its system object.
template <class S, class Make>
std::shared_ptr<const S> cached_system(SystemCache& cache, const std::string& key, Make make) {
  auto& slot = cache[key];
  if (!slot) slot = make();
  return std::static_pointer_cast<const S>(slot);
}

// A built-in system: its source, systems/src/<file>.cpp, defines its descriptor with a line that
// starts with the macro,
//   HYBRIDLEARN_BUILT_IN_SYSTEM(serpent, 2) { static const SystemDescriptor d = ...; return d; }
// CMake finds these lines in systems/src/*.cpp and generates the list the registry starts from
// (built_in_systems.cpp in the build tree), ordered by the second argument, so adding a system
// edits no central list (docs/systems.md, "Adding a system").
#define HYBRIDLEARN_BUILT_IN_SYSTEM(name, order) const SystemDescriptor& built_in_##name##_system()
// The generated list, in that order.
std::vector<SystemDescriptor> built_in_systems();

}  // namespace hybridlearn
