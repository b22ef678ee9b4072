#include "state.h"

#include <cstdio>

#include "hash.h"

namespace segwave {


namespace {
template <typename T>
uint64_t mix(uint64_t h, const std::vector<T>& v) {
  const uint64_t n = v.size();
  h = fnv1a(&n, sizeof n, h);
  return v.empty() ? h : fnv1a(v.data(), v.size() * sizeof(T), h);
}
template <typename T>
uint64_t mix_value(uint64_t h, const T& v) { return fnv1a(&v, sizeof v, h); }
}  // namespace

uint64_t state_hash(const SimulationState& s) {
  uint64_t h = kFnvOffset;
  h = mix(h, s.id);
  h = mix(h, s.species);
  h = mix(h, s.radius);
  h = mix(h, s.position);
  h = mix(h, s.velocity);
  h = mix(h, s.omega);
  h = mix(h, s.force);
  h = mix(h, s.torque);
  for (const auto& w : s.wall_spring) h = mix(h, w);
  h = mix(h, s.reference_position);
  h = mix_value(h, s.neighbor_builds);
  h = mix_value(h, s.step);
  h = mix_value(h, s.time);
  h = mix_value(h, s.drum_angle);
  h = mix_value(h, s.rng_state);
  const ObservationLog& o = s.observations;
  h = mix(h, o.step);
  for (const auto* column : {&o.time, &o.kinetic_energy, &o.max_overlap, &o.contacts_per_particle,
                             &o.wall_contacts_per_particle, &o.angle_of_repose, &o.q_mean, &o.front, &o.penetration,
                             &o.slice_z, &o.q})
    h = mix(h, *column);
  return h;
}

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace segwave
