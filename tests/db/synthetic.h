// Synthetic observation logs for the database tests and the plot smoke test: a drum of 14
// slices of 5 mm, samples every 0.5 s, q(t, z) shaped like the paper's Fig. 3 (region A: q rises
// everywhere, later further from z = 0; region B: a wave travelling into z < 0 and dissolving),
// with deterministic pseudo-noise per replica. Front and penetration from engine/observables.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "hash.h"
#include "observables.h"
#include "records.h"
#include "state.h"

namespace segwave::db::test {

// Uniform in [-1, 1), a pure function of its arguments.
inline double noise(uint64_t seed, uint64_t i, uint64_t k) {
  uint64_t x = seed * 0x9E3779B97F4A7C15ULL ^ (i + 1) * 0xBF58476D1CE4E5B9ULL ^ (k + 7) * 0x94D049BB133111EBULL;
  x ^= x >> 31;
  x *= 0xD6E8FEB86659FD39ULL;
  x ^= x >> 29;
  return static_cast<double>(x >> 11) / 4503599627370496.0 - 1.0;
}

// A log of `samples` samples for one run at this density ratio.
inline ObservationLog synthetic_log(double ratio, uint64_t seed, int samples = 121, double interval = 0.5) {
  const double length = 0.070, width = 0.005;
  const int slices = 14;
  ObservationLog log;
  for (int k = 0; k < slices; ++k) log.slice_z.push_back(-length / 2 + (k + 0.5) * width);
  const bool region_a = ratio >= 0.8;
  // Replicas differ by a few hundredths in q_inf, as real ones do.
  const double q_inf = (region_a ? 0.6 * std::min(1.0, std::log(1.0 + ratio) / std::log(3.0)) : 0.05) +
                       0.03 * noise(seed, 1000, 1000);
  for (int i = 0; i < samples; ++i) {
    const double t = i * interval;
    SegregationProfile profile;
    profile.z = log.slice_z;
    double sum = 0.0;
    for (int k = 0; k < slices; ++k) {
      const double z = log.slice_z[k];
      double q;
      if (region_a) {
        const double delay = std::abs(z) / 0.004;  // mixing reaches |z| at 4 mm/s
        q = t > delay ? q_inf * (1.0 - std::exp(-(t - delay) / 3.0)) : 0.0;
      } else {
        const double centre = -0.0008 * t;  // wave moves into z < 0 at 0.8 mm/s, reaching the cap at ~40 s
        const double fade = t < 40.0 ? 1.0 : std::exp(-(t - 40.0) / 5.0);
        const double wave = z < 0 && t > 0 ? 0.45 * std::exp(-std::pow((z - centre) / 0.006, 2)) * fade : 0.0;
        const double behind = z < 0 && z > centre && t > 0 ? 0.1 : 0.0;
        q = t > 0 ? std::max(wave, behind * fade) + (t > 5 ? q_inf : 0.0) : 0.0;
      }
      if (t > 0) q = std::clamp(q + 0.02 * noise(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(k)), 0.0, 1.0);
      profile.q.push_back(q);
      profile.two_species.push_back(q > 0 ? 1 : 0);
      const double reach = region_a ? -0.0005 * t : -0.0008 * t - 0.004;
      profile.large_volume_fraction.push_back(z > 0 || (t > 0 && z >= reach) ? 0.5 : 0.0);
      log.q.push_back(q);
      sum += q;
    }
    log.step.push_back(static_cast<int64_t>(i) * 5000);
    log.time.push_back(t);
    log.kinetic_energy.push_back(1e-7 * (1.0 + 0.1 * noise(seed, i, 99)));
    log.max_overlap.push_back(0.004);
    log.contacts_per_particle.push_back(4.5);
    log.wall_contacts_per_particle.push_back(0.3);
    log.angle_of_repose.push_back(i == 0 ? std::nan("") : 28.0 + 0.5 * noise(seed, i, 98));
    log.q_mean.push_back(sum / slices);
    log.front.push_back(wave_front(profile, FrontParams{}));
    log.penetration.push_back(penetration_depth(profile, FrontParams{}));
  }
  return log;
}

inline RunRow synthetic_run(double ratio, int64_t replica, const std::string& key) {
  RunRow r;
  r.key = key;
  r.density_ratio = ratio;
  r.replica = replica;
  r.seed = static_cast<uint64_t>(replica + 1);
  r.params_text = "scene.species.0.density = " + std::to_string(1300.0 * ratio) + "\n";
  r.status = RunStatus::done;
  r.step = 600000;
  r.total_steps = 600000;
  r.time = 60.0;
  r.duration = 60.0;
  r.particle_steps_per_s = 2.5e6;
  r.wall_seconds = 3600.0;
  r.engine_version = "0.1.0";
  r.git_commit = "0123456789ab";
  r.host = "testhost";
  r.updated_at = "2024-01-01T00:00:00.000Z";
  return r;
}

inline std::string synthetic_key(double ratio, int64_t replica) {
  return hex64(fnv1a(&replica, sizeof replica, fnv1a(&ratio, sizeof ratio)));
}

}  // namespace segwave::db::test
