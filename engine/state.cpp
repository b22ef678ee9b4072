#include "state.h"

#include <cstdio>
#include <string_view>
#include <vector>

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
  // The observation log: first the columns of schema 1 in their order then, only when the log
  // holds samples, the later ones in registry order. A state without samples (a benchmark, a
  // settled bed) so hashes as it did before the registry: reference hashes stay valid.
  const ObservationLog& o = s.observations;
  constexpr std::string_view kSchema1[] = {"kinetic_energy", "max_overlap", "contacts_per_particle",
                                           "wall_contacts_per_particle", "angle_of_repose", "q_mean", "front",
                                           "penetration"};
  std::vector<bool> mixed(kObservableCount, false);
  h = mix(h, o.step);
  h = mix(h, o.time);
  for (const std::string_view name : kSchema1) {
    const std::size_t i = find_observable(name);
    h = mix(h, o.columns[i]);
    mixed[i] = true;
  }
  h = mix(h, o.slice_z);
  const std::size_t q = find_observable("q");
  h = mix(h, o.columns[q]);
  mixed[q] = true;
  if (o.samples() > 0)
    for (std::size_t i = 0; i < kObservableCount; ++i)
      if (!mixed[i]) h = mix(h, o.columns[i]);
  return h;
}

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace segwave
