// Observables of a drum state: radial segregation q(z), the wave front, the penetration of
// large particles, the dynamic angle of repose. Pure functions of the particle arrays.
// SI units; definitions in docs/physics.md ("Observables").
#pragma once

#include <cstdint>
#include <vector>

#include "state.h"

namespace segwave {

struct SegregationProfile {
  std::vector<double> z;           // slice centres [m], ascending
  std::vector<double> q;           // q per slice, in [0, 1]
  std::vector<int32_t> n_small;    // particles of each species per slice
  std::vector<int32_t> n_large;
  std::vector<uint8_t> two_species;  // 1 where both species reach min_species_count
  std::vector<double> large_volume_fraction;  // large-particle share of the particle volume
  double q_mean = 0;               // mean of q over all slices (single-species slices count as 0)
};

// Slices cover [-length/2, length/2]; the last slice is narrower if the width does not divide
// the length. Particles are assigned by their centre.
SegregationProfile segregation_profile(const SimulationState& s, double drum_radius, double drum_length,
                                       const SegregationParams& p);

// Leading edge of the segregation wave in the small-particle half (z < 0): the position
// furthest from z = 0 at which q still exceeds the threshold, linearly interpolated between
// slice centres. NaN when no two-species slice with z < 0 exceeds it.
double wave_front(const SegregationProfile& profile, const FrontParams& p);

// Furthest axial position in z < 0 reached by large particles: the centre of the most
// negative slice whose large-volume fraction exceeds penetration_fraction; 0 when none does.
double penetration_depth(const SegregationProfile& profile, const FrontParams& p);

// Dynamic angle of repose [degrees] of the free surface in the x-y cross-section (gravity
// along -y), from a least-squares line through the highest particle surface points in
// vertical columns of the central part of the drum. NaN when too few columns are filled.
double angle_of_repose(const SimulationState& s, double drum_radius, double drum_length);

}  // namespace segwave
