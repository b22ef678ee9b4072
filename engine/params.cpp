#include "params.h"

#include <map>
#include <stdexcept>

#include "hash.h"
#include "param_table.h"
#include "state.h"  // hex64

namespace segwave {

namespace {

// A line or key as quoted in a message: at most 60 characters, control and non-ASCII bytes as
// '?' (a damaged file may hold anything, also megabytes on one line).
std::string shown(const std::string& text) {
  std::string out = text.substr(0, 60);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return text.size() > 60 ? out + "..." : out;
}

}  // namespace

void set_density_ratio(SimulationParams& p, double ratio) {
  p.scene.species[kSmall].density = ratio * p.scene.species[kLarge].density;
}

std::string canonical_text(const SimulationParams& p) {
  std::map<std::string, std::string> kv;
  for (const ParamSpec& spec : param_table())
    if (spec.in_text) kv[spec.key] = param_text(spec, p);
  std::string out;
  for (const auto& [k, v] : kv) out += k + " = " + v + "\n";
  return out;
}

SimulationParams params_from_canonical_text(const std::string& text) {
  std::map<std::string, std::string> kv;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (line.empty()) continue;
    const std::size_t eq = line.find(" = ");
    if (eq == std::string::npos) throw std::invalid_argument("parameter text: malformed line \"" + shown(line) + "\"");
    if (!kv.emplace(line.substr(0, eq), line.substr(eq + 3)).second)
      throw std::invalid_argument("parameter text: key " + shown(line.substr(0, eq)) + " repeated");
  }
  SimulationParams p;
  for (const ParamSpec& spec : param_table()) {
    if (!spec.in_text) continue;
    auto it = kv.find(spec.key);
    if (it == kv.end()) throw std::invalid_argument(std::string("parameter text: missing key ") + spec.key);
    set_param_text(spec, p, it->second);
    kv.erase(it);
  }
  if (!kv.empty()) throw std::invalid_argument("parameter text: unknown key " + shown(kv.begin()->first));
  return p;
}

std::string params_hash(const SimulationParams& p) {
  const std::string t = canonical_text(p);
  return hex64(fnv1a(t.data(), t.size()));
}

const char* integrator_name(Integrator integrator) {
  const char* name = "?";
  for_each_integrator([&](auto policy) {
    if (policy.id == integrator) name = policy.name;
  });
  return name;
}

std::string integrator_names() {
  std::string names;
  for_each_integrator([&](auto policy) { names += (names.empty() ? "\"" : ", \"") + std::string(policy.name) + "\""; });
  return names;
}

Integrator integrator_from_name(const std::string& name) {
  for (Integrator id : all_integrators())
    if (name == integrator_name(id)) return id;
  const std::string head = "numerics.integrator = \"" + name + "\": ";
  if (name == "symplectic_euler")
    throw std::invalid_argument(head +
                                "retired (it produced velocity Verlet's trajectory under another name, the "
                                "leapfrog identity: docs/physics.md); allowed values are " + integrator_names());
  throw std::invalid_argument(head + "allowed values are " + integrator_names());
}

const char* wall_friction_name(WallFriction law) {
  switch (law) {
    case WallFriction::spring: return "spring";
    case WallFriction::viscous: return "viscous";
  }
  return "?";
}

std::vector<WallFriction> all_wall_frictions() { return {WallFriction::spring, WallFriction::viscous}; }

WallFriction wall_friction_from_name(const std::string& name) {
  std::string names;
  for (WallFriction law : all_wall_frictions()) {
    if (name == wall_friction_name(law)) return law;
    names += (names.empty() ? "\"" : ", \"") + std::string(wall_friction_name(law)) + "\"";
  }
  throw std::invalid_argument("contact.wall_friction = \"" + name + "\": allowed values are " + names);
}

}  // namespace segwave
