#include "observations.h"

#include "simulation.h"

namespace segwave {

void record_sample(Simulation& sim) {
  const SimulationState& s = sim.state();
  const SimulationParams& p = s.params;
  const double n = static_cast<double>(s.size());
  const SegregationProfile profile =
      segregation_profile(s, p.drum.radius, p.drum.length, p.observe.segregation);
  ObservationLog& log = sim.mutable_state().observations;
  if (log.slice_z.empty()) log.slice_z = profile.z;
  log.step.push_back(s.step);
  log.time.push_back(s.time);
  log.kinetic_energy.push_back(kinetic_energy(s, sim.constants()));
  // The engine's ratio is per smaller radius; the log reports it per smaller diameter.
  log.max_overlap.push_back(0.5 * sim.last_stats().max_overlap_ratio);
  log.contacts_per_particle.push_back(2.0 * static_cast<double>(sim.last_stats().pair_contacts) / n);
  log.wall_contacts_per_particle.push_back(static_cast<double>(sim.last_stats().wall_contacts) / n);
  log.angle_of_repose.push_back(angle_of_repose(s, p.drum.radius, p.drum.length));
  log.q_mean.push_back(profile.q_mean);
  log.front.push_back(wave_front(profile, p.observe.front));
  log.penetration.push_back(penetration_depth(profile, p.observe.front));
  log.q.insert(log.q.end(), profile.q.begin(), profile.q.end());
}

}  // namespace segwave
