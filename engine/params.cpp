#include "params.h"

#include <cctype>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <type_traits>

#include "hash.h"
#include "number_text.h"
#include "state.h"

namespace segwave {

namespace {

std::string num(double v) { return text17(v); }
std::string num(int64_t v) { return std::to_string(v); }
std::string num(uint64_t v) { return std::to_string(v); }
std::string flag(bool b) { return b ? "true" : "false"; }

const char* kSpeciesKey[kNumSpecies] = {"small", "large"};

// The one list of canonical keys: `visit(key, field)` for every parameter that affects results.
template <typename P, typename Visit>
void visit_params(P& p, Visit&& visit) {
  visit("drum.radius", p.drum.radius);
  visit("drum.length", p.drum.length);
  visit("drum.omega", p.drum.omega);
  visit("drum.gravity", p.drum.gravity);
  visit("contact.k_n", p.contact.k_n);
  visit("contact.restitution_pp", p.contact.restitution_pp);
  visit("contact.restitution_pw", p.contact.restitution_pw);
  visit("contact.mu_pp", p.contact.mu_pp);
  visit("contact.mu_pw", p.contact.mu_pw);
  visit("contact.k_s_ratio", p.contact.k_s_ratio);
  visit("contact.gamma_s_ratio", p.contact.gamma_s_ratio);
  visit("contact.clip_attraction", p.contact.clip_attraction);
  visit("contact.wall_friction", p.contact.wall_friction);
  visit("contact.rotation", p.contact.rotation);
  visit("numerics.dt", p.numerics.dt);
  visit("numerics.steps_per_contact", p.numerics.steps_per_contact);
  visit("numerics.stiffness_scale", p.numerics.stiffness_scale);
  visit("numerics.integrator", p.numerics.integrator);
  visit("numerics.skin", p.numerics.skin);
  visit("numerics.allow_unstable_dt", p.numerics.allow_unstable_dt);
  visit("numerics.blowup_overlap_fraction", p.numerics.blowup_overlap_fraction);
  for (int s = 0; s < kNumSpecies; ++s) {
    const std::string base = std::string("scene.") + kSpeciesKey[s] + ".";
    visit(base + "diameter", p.scene.species[s].diameter);
    visit(base + "density", p.scene.species[s].density);
  }
  visit("scene.n_small", p.scene.n_small);
  visit("scene.n_large", p.scene.n_large);
  visit("scene.n_total", p.scene.n_total);
  visit("scene.fill_fraction", p.scene.fill_fraction);
  visit("scene.solid_fraction", p.scene.solid_fraction);
  visit("scene.seed", p.scene.seed);
  visit("scene.settle_speed_fraction", p.scene.settle_speed_fraction);
  visit("scene.settle_max_time", p.scene.settle_max_time);
  visit("observe.sample_interval", p.observe.sample_interval);
  visit("observe.segregation.slice_width", p.observe.segregation.slice_width);
  visit("observe.segregation.rings", p.observe.segregation.rings);
  visit("observe.segregation.min_species_count", p.observe.segregation.min_species_count);
  visit("observe.segregation.shuffles", p.observe.segregation.shuffles);
  visit("observe.front.threshold", p.observe.front.threshold);
  visit("observe.front.penetration_fraction", p.observe.front.penetration_fraction);
  visit("observe.front.margin", p.observe.front.margin);
  visit("observe.front.min_excess", p.observe.front.min_excess);
}

// A value as quoted in a message: at most 60 characters, control and non-ASCII bytes as '?'
// (a damaged file may hold anything, also megabytes on one line).
std::string shown(const std::string& text) {
  std::string out = text.substr(0, 60);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return text.size() > 60 ? out + "..." : out;
}

std::string to_text(double v) { return num(v); }
std::string to_text(int64_t v) { return num(v); }
std::string to_text(uint64_t v) { return num(v); }
std::string to_text(int v) { return std::to_string(v); }
std::string to_text(bool v) { return flag(v); }
std::string to_text(Integrator v) { return integrator_name(v); }
std::string to_text(WallFriction v) { return wall_friction_name(v); }

void from_text(const std::string& key, const std::string& text, double& v) {
  std::size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size()) throw std::invalid_argument(key + " = " + shown(text) + ": not a number");
}
template <typename Int>
void from_text_int(const std::string& key, const std::string& text, Int& v) {
  std::size_t used = 0;
  long long x = 0;
  unsigned long long ux = 0;
  // Digits only after an optional sign (stoull would take "-1" for 2^64 - 1, and both skip
  // leading blanks); the value must fit the field (a cast would wrap 4294967297 to 1).
  const bool plain = !text.empty() && (std::isdigit(static_cast<unsigned char>(text[0])) ||
                                       (text[0] == '-' && !std::is_unsigned_v<Int>));
  try {
    if (plain) {
      if constexpr (std::is_unsigned_v<Int>) ux = std::stoull(text, &used);
      else x = std::stoll(text, &used);
    }
  } catch (const std::exception&) {
    used = 0;
  }
  if (!plain || used != text.size()) throw std::invalid_argument(key + " = " + shown(text) + ": not an integer");
  const bool fits = std::is_unsigned_v<Int> ? ux <= std::numeric_limits<Int>::max()
                                            : x >= static_cast<long long>(std::numeric_limits<Int>::min()) &&
                                                  x <= static_cast<long long>(std::numeric_limits<Int>::max());
  if (!fits)
    throw std::invalid_argument(key + " = " + shown(text) + ": out of range (" +
                                std::to_string(std::numeric_limits<Int>::min()) + " to " +
                                std::to_string(std::numeric_limits<Int>::max()) + ")");
  if constexpr (std::is_unsigned_v<Int>) v = static_cast<Int>(ux);
  else v = static_cast<Int>(x);
}
void from_text(const std::string& key, const std::string& text, int64_t& v) { from_text_int(key, text, v); }
void from_text(const std::string& key, const std::string& text, uint64_t& v) { from_text_int(key, text, v); }
void from_text(const std::string& key, const std::string& text, int& v) { from_text_int(key, text, v); }
void from_text(const std::string& key, const std::string& text, bool& v) {
  if (text != "true" && text != "false") throw std::invalid_argument(key + " = " + shown(text) + ": not true or false");
  v = text == "true";
}
void from_text(const std::string& key, const std::string& text, Integrator& v) {
  (void)key;
  v = integrator_from_name(shown(text));  // a long or binary value is quoted cut short; it matches no name
}
void from_text(const std::string& key, const std::string& text, WallFriction& v) {
  (void)key;
  v = wall_friction_from_name(shown(text));
}

}  // namespace

std::string canonical_text(const SimulationParams& p) {
  std::map<std::string, std::string> kv;
  visit_params(p, [&](const std::string& key, const auto& field) { kv[key] = to_text(field); });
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
  visit_params(p, [&](const std::string& key, auto& field) {
    auto it = kv.find(key);
    if (it == kv.end()) throw std::invalid_argument("parameter text: missing key " + key);
    from_text(key, it->second, field);
    kv.erase(it);
  });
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

WallFriction wall_friction_from_name(const std::string& name) {
  if (name == "spring") return WallFriction::spring;
  if (name == "viscous") return WallFriction::viscous;
  throw std::invalid_argument("contact.wall_friction = \"" + name + "\": allowed values are \"spring\", \"viscous\"");
}

}  // namespace segwave
