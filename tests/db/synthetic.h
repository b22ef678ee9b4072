// Synthetic observation logs for the database tests and the plot smoke test: a drum of 14
// slices of 5 mm, samples every 0.5 s, q(t, z) shaped like the paper's Fig. 3 (region A: q rises
// everywhere, later further from z = 0; region B: a wave travelling into z < 0 and dissolving),
// with deterministic pseudo-noise per replica. Fronts and penetration from engine/observables.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hash.h"
#include "observables.h"
#include "observations.h"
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

// What one synthetic slice holds at time t: its radial segregation q before the noise is added,
// its large-volume share, and whether it holds one species only (then q = 0 exactly, with no
// floor, as a run reads such a slice; otherwise the slice counts as holding both species
// wherever its noisy q is above 0).
struct SyntheticSlice {
  double q = 0.0;
  double c_large = 0.0;
  bool one_species = false;
};

// A synthetic run: q(t, z) and c_large(t, z) of every slice, the noise on q and the mean angle
// of repose.
struct SyntheticDesign {
  std::function<SyntheticSlice(double t, double z)> slice;
  double q_noise = 0.02;          // amplitude of the uniform pseudo-noise added to q for t > 0
  double angle_of_repose = 28.0;  // mean [degree]; uniform pseudo-noise of +-0.5 degree
};

// The drum of every synthetic log: 14 slices of 5 mm over 70 mm.
inline constexpr double kSyntheticLength = 0.070, kSyntheticSliceWidth = 0.005;
inline constexpr int kSyntheticSlices = 14;
// The noise floor of every slice holding both species: q_floor 0.03 +- 0.01.
inline constexpr double kSyntheticFloor = 0.03, kSyntheticFloorSpread = 0.01;

// A log of `samples` samples of a designed run: every registered observable filled (per-slice
// ones from the design's q with the floor above and c_large; per-sample ones from the profile
// through engine/observables, or with plausible constants).
inline ObservationLog designed_log(const SyntheticDesign& design, uint64_t seed, int samples, double interval) {
  const double length = kSyntheticLength, width = kSyntheticSliceWidth;
  const int slices = kSyntheticSlices;
  ObservationLog log;
  for (int k = 0; k < slices; ++k) log.slice_z.push_back(-length / 2 + (k + 0.5) * width);
  const auto put = [&log](ObservableId id, double v) { log[id].push_back(v); };
  for (int i = 0; i < samples; ++i) {
    const double t = i * interval;
    SegregationProfile profile;
    profile.z = log.slice_z;
    for (int k = 0; k < slices; ++k) {
      profile.lo.push_back(log.slice_z[k] - width / 2);
      profile.hi.push_back(log.slice_z[k] + width / 2);
    }
    for (int k = 0; k < slices; ++k) {
      const SyntheticSlice cell = design.slice(t, log.slice_z[k]);
      double q = cell.one_species ? 0.0 : cell.q;
      if (t > 0 && !cell.one_species)
        q = std::clamp(q + design.q_noise * noise(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(k)), 0.0, 1.0);
      const bool two = q > 0;
      const double floor = two ? kSyntheticFloor : 0.0, spread = two ? kSyntheticFloorSpread : 0.0;
      const double excess = two ? std::max(0.0, (q - floor) / (1.0 - floor)) : 0.0;
      const double c_large = cell.c_large;
      profile.q.push_back(q);
      profile.q_v1.push_back(q);
      profile.q_floor.push_back(floor);
      profile.q_floor_sd.push_back(spread);
      profile.q_excess.push_back(excess);
      profile.two_species.push_back(two ? 1 : 0);
      profile.large_volume_fraction.push_back(c_large);
      log[obs("q")].push_back(q);
      log[obs("q_floor")].push_back(floor);
      log[obs("q_floor_sd")].push_back(spread);
      log[obs("q_excess")].push_back(excess);
      log[obs("c_large")].push_back(c_large);
      log[obs("mixing_index")].push_back(two ? q : std::nan(""));
      log[obs("n_small")].push_back(c_large < 0.5 ? 900 : 450);
      log[obs("n_large")].push_back(c_large > 0 ? 130 : 0);
    }
    double sum = 0.0, floor_sum = 0.0, excess_sum = 0.0;
    for (int k = 0; k < slices; ++k) sum += profile.q[k], floor_sum += profile.q_floor[k], excess_sum += profile.q_excess[k];
    log.step.push_back(static_cast<int64_t>(i) * 5000);
    log.time.push_back(t);
    const SegregationWave low = segregation_wave(profile, FrontParams{}, HalfDrum::small_half);
    const SegregationWave high = segregation_wave(profile, FrontParams{}, HalfDrum::large_half);
    put(obs("kinetic_energy"), 1e-7 * (1.0 + 0.1 * noise(seed, i, 99)));
    put(obs("max_overlap"), 0.004);
    put(obs("contacts_per_particle"), 4.5);
    put(obs("wall_contacts_per_particle"), 0.3);
    put(obs("angle_of_repose"), i == 0 ? std::nan("") : design.angle_of_repose + 0.5 * noise(seed, i, 98));
    put(obs("q_mean"), sum / slices);
    put(obs("front"), low.edge);
    put(obs("penetration"), penetration_depth(profile, FrontParams{}));
    put(obs("q_excess_mean"), excess_sum / slices);
    put(obs("q_floor_mean"), floor_sum / slices);
    put(obs("front_peak_z"), low.peak_z);
    put(obs("front_peak"), low.peak);
    put(obs("front_high"), high.edge);
    put(obs("front_high_peak_z"), high.peak_z);
    put(obs("front_high_peak"), high.peak);
    put(obs("mixing_index_slices"), 0.8 * sum / slices);
    put(obs("mixing_index_drum"), 1.0 - t / (t + 10.0));
    put(obs("bed_height"), i == 0 ? 0.0003 : 0.0001 * noise(seed, i, 97));
    put(obs("interface_width"), 0.0005 + 0.001 * t);
    put(obs("flowing_layer_thickness"), i == 0 ? std::nan("") : 0.008 + 0.0005 * noise(seed, i, 96));
    put(obs("surface_speed"), i == 0 ? std::nan("") : 0.12 + 0.01 * noise(seed, i, 95));
    put(obs("q_mean_v1"), 0.95 * sum / slices);
    put(obs("front_v1"), wave_front_v1(profile, FrontParams{}));
  }
  check_log(log);  // every column filled
  return log;
}

// A log of `samples` samples for one run at this density ratio, q(t, z) shaped like the paper's
// Fig. 3 (region A: q rises everywhere, later further from z = 0; region B: a wave travelling
// into z < 0 and dissolving), a floor of 0.03 +- 0.01.
inline ObservationLog synthetic_log(double ratio, uint64_t seed, int samples = 121, double interval = 0.5) {
  const bool region_a = ratio >= 0.8;
  // Replicas differ by a few hundredths in q_inf, as real ones do.
  const double q_inf = (region_a ? 0.6 * std::min(1.0, std::log(1.0 + ratio) / std::log(3.0)) : 0.05) +
                       0.03 * noise(seed, 1000, 1000);
  SyntheticDesign design;
  design.slice = [region_a, q_inf](double t, double z) {
    SyntheticSlice cell;
    if (region_a) {
      const double delay = std::abs(z) / 0.004;  // mixing reaches |z| at 4 mm/s
      cell.q = t > delay ? q_inf * (1.0 - std::exp(-(t - delay) / 3.0)) : 0.0;
    } else {
      const double centre = -0.0008 * t;  // wave moves into z < 0 at 0.8 mm/s, reaching the cap at ~40 s
      const double fade = t < 40.0 ? 1.0 : std::exp(-(t - 40.0) / 5.0);
      const double wave = z < 0 && t > 0 ? 0.45 * std::exp(-std::pow((z - centre) / 0.006, 2)) * fade : 0.0;
      const double behind = z < 0 && z > centre && t > 0 ? 0.2 : 0.0;
      cell.q = t > 0 ? std::max(wave, behind * fade) + (t > 5 ? q_inf : 0.0) : 0.0;
    }
    const double reach = region_a ? -0.0005 * t : -0.0008 * t - 0.004;
    cell.c_large = z > 0 || (t > 0 && z >= reach) ? 0.5 : 0.0;
    return cell;
  };
  return designed_log(design, seed, samples, interval);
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
