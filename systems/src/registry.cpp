#include "hybridlearn/systems/registry.hpp"

#include <climits>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {

SystemKeys::SystemKeys(const SystemDescriptor& system, std::map<std::string, KeyValue> given)
    : system_(&system), given_(std::move(given)) {
  for (const auto& [key, v] : given_) {
    const KeySpec* spec = find_key(system.keys, key);
    if (!spec)
      throw ValidationError(key, "unknown key for system '" + system.name + "' (expected one of " + key_names(system.keys) + ")");
    check_value(*spec, v);
  }
}

const KeyValue& SystemKeys::value(const std::string& key) const {
  if (auto it = given_.find(key); it != given_.end()) return it->second;
  const KeySpec* spec = find_key(system_->keys, key);
  if (!spec || !spec->default_value) throw Error("system '" + system_->name + "' read key '" + key + "' without a default");
  return *spec->default_value;
}

int SystemKeys::count(const std::string& key) const {
  const std::int64_t v = integer(key);
  if (v < INT_MIN || v > INT_MAX) throw ValidationError(key, "integer out of range, got " + std::to_string(v));
  return static_cast<int>(v);
}

namespace {
// The built-in systems come first; `built_in` counts them, so nothing is kept in step by hand.
struct Registry {
  std::vector<SystemDescriptor> list;
  std::size_t built_in = 0;
};
Registry& the_registry() {
  static Registry r = [] {
    Registry made{built_in_systems()};
    made.built_in = made.list.size();
    return made;
  }();
  return r;
}
std::vector<SystemDescriptor>& registry() { return the_registry().list; }
}  // namespace

const std::vector<SystemDescriptor>& system_registry() { return registry(); }

const SystemDescriptor& find_system(const std::string& name) {
  std::string names;
  for (const auto& d : registry()) {
    if (d.name == name) return d;
    names += (names.empty() ? "" : ", ") + d.name;
  }
  throw ValidationError("name", "unknown system '" + name + "' (available: " + names + ")");
}

void register_system(SystemDescriptor descriptor, bool replace) {
  if (descriptor.name.empty() || !descriptor.build) throw ValidationError("name", "a system needs a name and a build function");
  auto& all = registry();
  const std::size_t built_in = the_registry().built_in;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].name != descriptor.name) continue;
    if (!replace || i < built_in)
      throw ValidationError("name", "a system named '" + descriptor.name + "' is already registered" +
                                        (i < built_in ? " (built in)" : ""));
    all[i] = std::move(descriptor);
    return;
  }
  all.push_back(std::move(descriptor));
}

}  // namespace hybridlearn
