// Observables of a drum configuration: radial segregation q(z) with its measured noise floor,
// the segregation wave, the penetration of large particles, the contact mixing index, the free
// surface (angle of repose, bed height), the flowing layer, the axial interface width. Pure
// functions of the particle arrays and the drum geometry passed in. SI units; exact
// definitions, defaults and edge cases in docs/observables.md.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "neighbor.h"
#include "state.h"

namespace segwave {

inline constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

struct SegregationProfile {
  std::vector<double> z;           // slice centres [m], ascending
  std::vector<double> lo, hi;      // slice edges [m]
  std::vector<double> q;           // q per slice, normalised by its own orientation, in [0, 1]
  std::vector<double> q_floor;     // mean q over the shuffled relabellings (0 where q is 0 by rule)
  std::vector<double> q_floor_sd;  // their sample standard deviation
  std::vector<double> q_excess;    // max(0, (q - q_floor) / (1 - q_floor))
  std::vector<double> q_v1;        // q normalised as schema 1 did (the larger of both cores)
  std::vector<int32_t> n_small;    // particles of each species per slice
  std::vector<int32_t> n_large;
  std::vector<uint8_t> two_species;  // 1 where both species reach min_species_count
  std::vector<double> large_volume_fraction;  // c_large: large-particle share of the particle volume
  // Means over all slices (single-species and empty slices count as 0).
  double q_mean = 0, q_floor_mean = 0, q_excess_mean = 0, q_v1_mean = 0;
};

// The generator seed of the floor's relabellings of one slice: a pure function of the run seed,
// the step and the slice index (FNV-1a of the three as little-endian 64-bit words), so that the
// floor's bits depend on nothing else: not on threads, resumes or the particle order.
uint64_t floor_seed(uint64_t run_seed, int64_t step, int slice);

// Slices cover [-length/2, length/2]; the last slice is narrower if the width does not divide
// the length. Particles are assigned by their centre; within a slice every sum runs in id order.
// The floor takes p.shuffles relabellings per slice, seeded by floor_seed(run_seed, step, slice).
SegregationProfile segregation_profile(const SimulationState& s, double drum_radius, double drum_length,
                                       const SegregationParams& p, uint64_t run_seed = 0, int64_t step = 0);

// The segregation wave on one side of the initial interface z = 0: the contiguous run of
// slices from the interface slice outward whose q exceeds q_floor by `margin` floor spreads and
// whose q_excess reaches `min_excess`.
struct SegregationWave {
  double edge = kNoValue;    // leading edge [m]; NaN without a wave
  double peak_z = kNoValue;  // centre of the run's slice with the largest q_excess [m]
  double peak = kNoValue;    // that q_excess
  int slices = 0;            // slices in the run
  bool at_cap = false;       // the run reaches the end slice of its side
};
enum class HalfDrum : int { small_half = -1, large_half = 1 };
SegregationWave segregation_wave(const SegregationProfile& profile, const FrontParams& p, HalfDrum side);

// Schema 1's front, kept for comparison: the most negative z < 0 at which q_v1 (of two-species
// slices) exceeds `threshold`, interpolated between slice centres; NaN when none does.
double wave_front_v1(const SegregationProfile& profile, const FrontParams& p);

// Furthest axial position in z < 0 reached by large particles: the centre of the most
// negative slice whose large-volume fraction exceeds penetration_fraction; 0 when none does.
double penetration_depth(const SegregationProfile& profile, const FrontParams& p);

// Particle-particle contacts (centre distance below the sum of the radii) and the contact
// mixing index M = 1 - unlike contacts / their expectation when the contacts' ends are paired
// at random (docs/observables.md). Per slice: the contacts whose midpoint lies in it, against
// the ends of those contacts; pooled: the slices' sums; drum: all contacts against all ends.
// Counts are integers, so the result depends on the set of contacts only, not on their order.
struct ContactStats {
  std::vector<double> mixing_index;     // per slice; NaN where the slice's contacts lack either species
  double mixing_index_slices = kNoValue;
  double mixing_index_drum = kNoValue;
  int64_t pair_contacts = 0;            // touching pairs
  int64_t wall_contacts = 0;            // touching (particle, wall surface) pairs: mantle, two caps
  double max_overlap = 0;               // largest overlap / smaller diameter, pairs and walls
};
// `list` must hold every pair closer than the sum of the radii (a Verlet list of the current
// positions, or one built with skin 0 from them).
ContactStats contact_stats(const SimulationState& s, const NeighborList& list, double drum_radius,
                           double drum_length, const SegregationParams& p);
// A neighbour list of the state's current positions with skin 0 (for files, not for runs).
NeighborList contact_list(const SimulationState& s, double drum_radius, double drum_length);

// The free surface in the x-y cross-section (gravity along -y): y = intercept + slope x, a
// least-squares line through the surface heights of vertical columns of the central part of the
// drum. NaN slope and intercept when too few columns are filled.
struct FreeSurface {
  double slope = kNoValue;
  double intercept = kNoValue;  // height of the surface above the axis at x = 0 [m]: the bed height
};
FreeSurface free_surface(const SimulationState& s, double drum_radius, double drum_length);

// Dynamic angle of repose [degrees]: atan(|slope|) of free_surface. NaN when undefined.
double angle_of_repose(const SimulationState& s, double drum_radius, double drum_length);

// The flowing layer along the line through the axis perpendicular to the free surface: the
// depth at which the mean downslope velocity changes sign, and the mean downslope velocity of
// the top layer (centres within one large diameter of the surface). NaN without velocities,
// without a surface, or while the surface flow is not resolved (docs/observables.md).
struct FlowingLayer {
  double thickness = kNoValue;      // [m]
  double surface_speed = kNoValue;  // [m/s], positive downslope
};
FlowingLayer flowing_layer(const SimulationState& s, double drum_radius, double drum_length,
                           const FreeSurface& surface);

// Axial width of the small/large interface [m]: from where the large share of the particle
// volume along z (spheres cut exactly into bins of a quarter of the smaller diameter) first
// exceeds 0.1, scanning from the low cap, to where it last falls below 0.9, scanning from the
// high cap, each interpolated between bin centres. NaN unless both species are present.
double interface_width(const SimulationState& s, double drum_length);

// The ranges of the parameter table (param_table.h) of the analysis settings that `study observe`
// does not check itself (shuffles, margin, min_excess); validate() checks them with every other.
// Throws ParamError (a std::invalid_argument) naming the key, the value and the allowed range.
void validate_observe(const ObservationSettings& o);

}  // namespace segwave
