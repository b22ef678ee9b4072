// A synthetic paper study for the results pipeline (scripts/paper_results, tests/paper/): the
// density ratios of examples/fig2.toml in the paper's 70 mm drum (14 slices of 5 mm, a sample
// every 0.5 s for 60 s), built to contain the paper's findings with answers known in closed form:
//
// - region A (ratio >= 1): q of slice k rises as P (1 - exp(-(t - d_k) / tau)) once the mixing,
//   travelling from z = 0 at v_a, reaches it (d_k = |z_k| / v_a; one species before), so that
//   its time to 90 % of the plateau is d_k + tau ln 10 and to 50 % d_k + tau ln 2;
// - region B (ratio < 0.8): a tongue of large spheres (the wave) whose tip moves from z = 0 to
//   the low cap at v_b, raising q of the slices it covers by kTongueQ times the covered share
//   of the slice; it fades (exp(-(t - t_fade) / kFadeTime)) from t_fade = arrival + 0.25 s on.
//   Replica 1 of ratio 0.5 has a tongue of kDetachedTongue only, so the wave detaches from the
//   interface (the recorded front, anchored there, loses it; the pipeline's wave must not);
// - the right half of region B is mixed (q at the floor): no wave there.
// The tongue's times are placed a quarter of a sample interval from the sample times, so that
// the noise on q cannot move a crossing to another sample.
//
// paper_snapshot() builds the particles of a run at ratio 0.5 at the Fig. 4 times: a lattice bed
// below a surface tilted at kSnapshotAngle, with a core of large spheres that is designed, not
// simulated (see the function).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "params.h"
#include "state.h"
#include "synthetic.h"

namespace segwave::db::test {

inline const std::vector<double> kPaperRatios = {0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0};
inline constexpr double kPaperInterval = 0.5;   // [s] between samples
inline constexpr int kPaperSamples = 121;       // 0 to 60 s
inline constexpr double kPaperNoise = 0.005;    // amplitude of the noise on q
inline constexpr double kPlateauStart = 40.0, kPlateauEnd = 60.0;  // [s]

// Region A.
inline constexpr double kMixingSpeed = 0.002;  // v_a [m/s]
inline constexpr double kRiseTime = 4.0;       // tau [s]
inline double plateau_q(double ratio) {        // P: rises to ratio 2, then falls
  if (ratio < 1.25) return 0.45;
  if (ratio < 1.75) return 0.55;
  if (ratio < 2.25) return 0.62;
  if (ratio < 2.75) return 0.55;
  return 0.48;
}

// Region B.
inline constexpr double kTongueQ = 0.42;           // q above the floor of a slice the tongue fills
inline constexpr double kFadeTime = 2.9;           // [s]
inline constexpr double kDetachedTongue = 0.012;   // [m] length of replica 1's tongue at ratio 0.5
inline constexpr double kWaveStart = 1.25;         // [s] the interface slice first joins the wave
inline double arrival_design(double ratio) {       // [s] the end slice first joins the wave
  return ratio < 0.375 ? 29.75 : ratio < 0.625 ? 39.75 : 34.75;
}
inline double residual_excess(double ratio) {      // q_excess left after the wave has gone
  return ratio < 0.375 ? 0.05 : ratio < 0.625 ? 0.0 : 0.06;
}
// Share of a slice's width (times the width) the tongue must cover for the slice to join the
// wave: its q_excess, residual + kTongueQ c / (1 - floor), reaches the front's min_excess (0.1).
inline double joining_cover(double ratio) {
  return (FrontParams{}.min_excess - residual_excess(ratio)) * (1.0 - kSyntheticFloor) / kTongueQ *
         kSyntheticSliceWidth;
}
// Tip speed [m/s] and the time the tip would have left z = 0 (before t = 0: the first crossing
// is kWaveStart): the tip covers joining_cover() of the interface slice at kWaveStart and of
// the end slice (30 mm further) at arrival_design.
inline double tip_speed(double ratio) {
  return (kSyntheticLength / 2 - kSyntheticSliceWidth) / (arrival_design(ratio) - kWaveStart);
}
inline double tip_start(double ratio) { return kWaveStart - joining_cover(ratio) / tip_speed(ratio); }
inline double tip_z(double ratio, double t) {
  return std::max(-tip_speed(ratio) * (t - tip_start(ratio)), -kSyntheticLength / 2);
}
inline double fade_start(double ratio) { return arrival_design(ratio) + 0.25; }
// The last time a slice the tongue fills still joins the wave while it fades.
inline double dissolved_design(double ratio) {
  return fade_start(ratio) +
         kFadeTime * std::log(kTongueQ / ((FrontParams{}.min_excess - residual_excess(ratio)) * (1.0 - kSyntheticFloor)));
}

inline bool region_a(double ratio) { return ratio >= 0.8; }

inline SyntheticDesign paper_design(double ratio, int64_t replica) {
  SyntheticDesign d;
  d.q_noise = kPaperNoise;
  d.angle_of_repose = 26.0 + 1.5 * std::log2(ratio);  // steeper with heavier small spheres
  const bool detached = !region_a(ratio) && replica == 1;
  d.slice = [ratio, detached](double t, double z) {
    SyntheticSlice c;
    const double w = kSyntheticSliceWidth, lo = z - w / 2, hi = z + w / 2;
    if (t <= 0) {  // the settled bed: each slice one species
      c.one_species = true;
      c.c_large = z > 0 ? 1.0 : 0.0;
      return c;
    }
    if (region_a(ratio)) {
      const double delay = std::abs(z) / kMixingSpeed;
      if (t <= delay) {
        c.one_species = true;
        c.c_large = z > 0 ? 1.0 : 0.0;
        return c;
      }
      const double mixed = std::min(1.0, (t - delay) / 20.0);
      c.q = plateau_q(ratio) * (1.0 - std::exp(-(t - delay) / kRiseTime));
      c.c_large = z > 0 ? 1.0 - 0.4 * mixed : 0.4 * mixed;
      return c;
    }
    const double floor_q = kSyntheticFloor + (1.0 - kSyntheticFloor) * residual_excess(ratio);
    if (z > 0) {  // the small spheres mix into the large half through the surface: no wave
      c.q = floor_q;
      c.c_large = 1.0 - 0.3 * std::min(1.0, t / 20.0);
      return c;
    }
    const double tip = tip_z(ratio, t);
    const double rear = detached ? std::min(0.0, -tip_speed(ratio) * (t - tip_start(ratio)) + kDetachedTongue) : 0.0;
    const double cover = std::max(0.0, std::min(hi, rear) - std::max(lo, tip)) / w;
    if (hi <= tip) {  // not reached yet: small spheres only
      c.one_species = true;
      return c;
    }
    const double fade = t > fade_start(ratio) ? std::exp(-(t - fade_start(ratio)) / kFadeTime) : 1.0;
    c.q = floor_q + kTongueQ * cover * fade;
    c.c_large = 0.3 + 0.4 * cover * fade;
    return c;
  };
  return d;
}

// The parameters of a synthetic run: the paper's (the defaults) at this ratio and replica.
inline SimulationParams paper_params(double ratio, int64_t replica) {
  SimulationParams p;
  p.scene.species[kSmall].density = ratio * p.scene.species[kLarge].density;
  p.scene.seed = static_cast<uint64_t>(1 + replica);
  return p;
}

// ---- Fig. 4 ----------------------------------------------------------------------------------
inline constexpr double kSnapshotAngle = 28.0;  // [degree] of the designed free surface
inline const std::vector<double> kSnapshotTimes = {1.3, 10.3, 30.5};
// The designed large-sphere core (centres at least kCoreDepth below the surface and within the
// radius given of the axis): at 1.3 s a tongue from z = 0 to kTongueTip13, of radius R/2 up to
// kTongueStep13 and R/3 beyond (smaller further from the interface); at 10.3 s a core of R/2
// over [kCore103Far, kCore103Near), the slices nearer z = 0 mixed (large with probability
// kMixedShare: it dissolved where it was); at 30.5 s the whole small half mixed. The large half:
// large only at 1.3 s, then mixed with small ones. No large sphere within kCoreDepth of the
// surface in the small half at 1.3 s.
inline constexpr double kCoreDepth = 0.005;  // [m] below the designed surface
inline constexpr double kTongueStep13 = -0.010, kTongueTip13 = -0.020;  // [m]
inline constexpr double kCore103Far = -0.030, kCore103Near = -0.020;    // [m]
inline constexpr double kMixedShare = 0.3;

// The particles at time t (one of kSnapshotTimes): a jittered cubic lattice of 2.1 mm in the
// lower half of the drum below the plane y = tan(kSnapshotAngle) x (rising towards +x, as the
// drum turning at omega > 0 leaves it), each site one sphere, species as designed above.
inline SimulationState paper_snapshot(const SimulationParams& p, double t, int64_t step) {
  SimulationState s;
  s.params = p;
  s.step = step;
  s.time = t;
  s.drum_angle = p.drum.omega * t;
  const double R = p.drum.radius, half = p.drum.length / 2, a = 0.0021;
  const double slope = std::tan(kSnapshotAngle * M_PI / 180.0), cos_angle = std::cos(kSnapshotAngle * M_PI / 180.0);
  const double r_small = p.scene.species[kSmall].diameter / 2, r_large = p.scene.species[kLarge].diameter / 2;
  const int n = static_cast<int>(std::ceil(R / a));
  const int nz = static_cast<int>(std::ceil(half / a));
  uint64_t site = 0;
  for (int iz = -nz; iz <= nz; ++iz)
    for (int iy = -n; iy <= n; ++iy)
      for (int ix = -n; ix <= n; ++ix, ++site) {
        const double x = (ix + 0.2 * noise(7, site, 1)) * a, y = (iy + 0.2 * noise(7, site, 2)) * a;
        const double z = (iz + 0.5 + 0.2 * noise(7, site, 3)) * a;
        const double depth = (slope * x - y) * cos_angle, r_perp = std::hypot(x, y);
        if (depth < r_small || r_perp > R - r_large || std::abs(z) > half - r_large) continue;
        const double draw = 0.5 * (noise(11, site, static_cast<uint64_t>(t * 10)) + 1.0);  // uniform [0, 1)
        bool large;
        if (z > 0) {
          large = t < 5.0 || draw < 0.6;
        } else if (t < 5.0) {
          const double radius = z >= kTongueStep13 ? R / 2 : z >= kTongueTip13 ? R / 3 : 0.0;
          large = depth >= kCoreDepth && r_perp < radius;
        } else if (t < 20.0) {
          const bool core = z >= kCore103Far && z < kCore103Near;
          large = core ? depth >= kCoreDepth && r_perp < R / 2 : z >= kCore103Near && draw < kMixedShare;
        } else {
          large = draw < kMixedShare;
        }
        s.id.push_back(static_cast<int32_t>(s.id.size()));
        s.species.push_back(large ? kLarge : kSmall);
        s.radius.push_back(large ? r_large : r_small);
        s.position.emplace_back(x, y, z);
      }
  s.velocity.assign(s.size(), Vec3::Zero());
  s.omega.assign(s.size(), Vec3::Zero());
  return s;
}

}  // namespace segwave::db::test
