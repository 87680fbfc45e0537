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

struct SystemBuild {
  std::shared_ptr<const HybridSystem> system;
  std::function<LearningProblem(std::uint64_t seed)> make_problem;  // thread-safe
  std::string shape_key;        // learners of builds with equal keys may share a batch
  std::string summary;          // the shape in words for train's header ("eta=4 k=32")
  LearnerDefaults learner_defaults = nullptr;  // applied after the mode, before explicit keys
  std::string default_integrator = "dopri";
};

struct SystemDescriptor {
  std::string name;  // "brockett"
  std::string doc;   // one line
  std::vector<KeySpec> keys;
  // A closure, so that a system defined at run time (a Python one, python/py_system.cpp) can
  // carry its callables.
  std::function<SystemBuild(const SystemKeys& keys, SystemCache& cache)> build;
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

// The built-in descriptors, each defined beside its system.
const SystemDescriptor& brockett_descriptor();
const SystemDescriptor& serpent_descriptor();
const SystemDescriptor& scooter_descriptor();

}  // namespace hybridlearn
