#include "params.h"

#include <cstdio>
#include <map>
#include <stdexcept>

#include "hash.h"
#include "state.h"

namespace segwave {

namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string num(int64_t v) { return std::to_string(v); }
std::string num(uint64_t v) { return std::to_string(v); }
std::string flag(bool b) { return b ? "true" : "false"; }

const char* kSpeciesKey[kNumSpecies] = {"small", "large"};

}  // namespace

std::string canonical_text(const SimulationParams& p) {
  std::map<std::string, std::string> kv;
  kv["drum.radius"] = num(p.drum.radius);
  kv["drum.length"] = num(p.drum.length);
  kv["drum.omega"] = num(p.drum.omega);
  kv["drum.gravity"] = num(p.drum.gravity);
  kv["contact.k_n"] = num(p.contact.k_n);
  kv["contact.restitution_pp"] = num(p.contact.restitution_pp);
  kv["contact.restitution_pw"] = num(p.contact.restitution_pw);
  kv["contact.mu_pp"] = num(p.contact.mu_pp);
  kv["contact.mu_pw"] = num(p.contact.mu_pw);
  kv["contact.k_s_ratio"] = num(p.contact.k_s_ratio);
  kv["contact.gamma_s_ratio"] = num(p.contact.gamma_s_ratio);
  kv["contact.clip_attraction"] = flag(p.contact.clip_attraction);
  kv["numerics.dt"] = num(p.numerics.dt);
  kv["numerics.steps_per_contact"] = num(p.numerics.steps_per_contact);
  kv["numerics.stiffness_scale"] = num(p.numerics.stiffness_scale);
  kv["numerics.integrator"] = integrator_name(p.numerics.integrator);
  kv["numerics.skin"] = num(p.numerics.skin);
  kv["numerics.allow_unstable_dt"] = flag(p.numerics.allow_unstable_dt);
  kv["numerics.blowup_overlap_fraction"] = num(p.numerics.blowup_overlap_fraction);
  for (int s = 0; s < kNumSpecies; ++s) {
    const std::string base = std::string("scene.") + kSpeciesKey[s] + ".";
    kv[base + "diameter"] = num(p.scene.species[s].diameter);
    kv[base + "density"] = num(p.scene.species[s].density);
  }
  kv["scene.n_small"] = num(p.scene.n_small);
  kv["scene.n_large"] = num(p.scene.n_large);
  kv["scene.n_total"] = num(p.scene.n_total);
  kv["scene.fill_fraction"] = num(p.scene.fill_fraction);
  kv["scene.solid_fraction"] = num(p.scene.solid_fraction);
  kv["scene.seed"] = num(p.scene.seed);
  kv["scene.settle_ke_fraction"] = num(p.scene.settle_ke_fraction);
  kv["scene.settle_max_time"] = num(p.scene.settle_max_time);
  std::string out;
  for (const auto& [k, v] : kv) out += k + " = " + v + "\n";
  return out;
}

std::string params_hash(const SimulationParams& p) {
  const std::string t = canonical_text(p);
  return hex64(fnv1a(t.data(), t.size()));
}

const char* integrator_name(Integrator integrator) {
  switch (integrator) {
    case Integrator::velocity_verlet: return "velocity_verlet";
    case Integrator::symplectic_euler: return "symplectic_euler";
  }
  return "?";
}

Integrator integrator_from_name(const std::string& name) {
  if (name == "velocity_verlet") return Integrator::velocity_verlet;
  if (name == "symplectic_euler") return Integrator::symplectic_euler;
  throw std::invalid_argument("numerics.integrator = \"" + name +
                              "\": allowed values are \"velocity_verlet\", \"symplectic_euler\"");
}

}  // namespace segwave
