// The observable registry: the one list of what a run records at every sample. It drives the
// observation log (engine/state.h), the checkpoint's /observables layout, the database columns
// and their migration, the `study query` and `study observe` columns, and the table in
// docs/observables.md (a test compares the two). Adding an observable is one entry below plus
// its compute function (engine/observations.cpp). Definitions: docs/observables.md.
#pragma once

#include <cstddef>
#include <iterator>
#include <string_view>
#include <vector>

namespace segwave {

class SampleContext;  // engine/observations.h: one configuration and what is computed from it

enum class ObservableShape : int {
  per_sample,  // one value per sample: a column of M values
  per_slice,   // one value per axial slice per sample: M x S values, row-major
};

// Appends this sample's value (per_sample) or its S slice values (per_slice) to `column`.
using ComputeObservable = void (*)(SampleContext& context, std::vector<double>& column);

struct ObservableSpec {
  std::string_view name;     // /observables/<name>, the database column, the query column
  ObservableShape shape;
  std::string_view unit;     // H5MD unit string ("m", "m s-1", "J", "degree"); "" = dimensionless
  // Per-sample only: "" or the name of its plateau mean in the summary table and in `study
  // query fig2` (with _stderr and _block_stderr beside it), e.g. "q_inf" for q_mean.
  std::string_view plateau;
  // Per-sample only: "" or its column name in `study query front`.
  std::string_view front_column;
  ComputeObservable compute;
  std::string_view doc;      // one line: the "meaning" column of docs/observables.md
};

// The compute functions, one per entry (engine/observations.cpp).
namespace compute {
void kinetic_energy(SampleContext&, std::vector<double>&);
void max_overlap(SampleContext&, std::vector<double>&);
void contacts_per_particle(SampleContext&, std::vector<double>&);
void wall_contacts_per_particle(SampleContext&, std::vector<double>&);
void angle_of_repose(SampleContext&, std::vector<double>&);
void q_mean(SampleContext&, std::vector<double>&);
void front(SampleContext&, std::vector<double>&);
void penetration(SampleContext&, std::vector<double>&);
void q_excess_mean(SampleContext&, std::vector<double>&);
void q_floor_mean(SampleContext&, std::vector<double>&);
void front_peak_z(SampleContext&, std::vector<double>&);
void front_peak(SampleContext&, std::vector<double>&);
void front_high(SampleContext&, std::vector<double>&);
void front_high_peak_z(SampleContext&, std::vector<double>&);
void front_high_peak(SampleContext&, std::vector<double>&);
void mixing_index_slices(SampleContext&, std::vector<double>&);
void mixing_index_drum(SampleContext&, std::vector<double>&);
void bed_height(SampleContext&, std::vector<double>&);
void interface_width(SampleContext&, std::vector<double>&);
void flowing_layer_thickness(SampleContext&, std::vector<double>&);
void surface_speed(SampleContext&, std::vector<double>&);
void q_mean_v1(SampleContext&, std::vector<double>&);
void front_v1(SampleContext&, std::vector<double>&);
void n_small(SampleContext&, std::vector<double>&);
void n_large(SampleContext&, std::vector<double>&);
void q(SampleContext&, std::vector<double>&);
void q_floor(SampleContext&, std::vector<double>&);
void q_floor_sd(SampleContext&, std::vector<double>&);
void q_excess(SampleContext&, std::vector<double>&);
void c_large(SampleContext&, std::vector<double>&);
void mixing_index(SampleContext&, std::vector<double>&);
}  // namespace compute

// Order matters: it is the order of the checkpoint items (and so of their checksum), of the
// database columns and of the query columns. The entries recorded before the registry existed
// (schema 1) come first, in their old order. Append new ones; never reorder or rename.
inline constexpr ObservableSpec kObservables[] = {
    // clang-format off
    {"kinetic_energy", ObservableShape::per_sample, "J", "", "", compute::kinetic_energy,
     "mean kinetic energy per particle, translation + rotation"},
    {"max_overlap", ObservableShape::per_sample, "", "", "", compute::max_overlap,
     "largest overlap / smaller diameter, pairs and walls (the last step; study observe: the geometry)"},
    {"contacts_per_particle", ObservableShape::per_sample, "", "", "", compute::contacts_per_particle,
     "particle-particle contacts per particle, each contact counted for both"},
    {"wall_contacts_per_particle", ObservableShape::per_sample, "", "", "", compute::wall_contacts_per_particle,
     "particle-wall contacts (mantle and caps) per particle"},
    {"angle_of_repose", ObservableShape::per_sample, "degree", "", "", compute::angle_of_repose,
     "dynamic angle of repose of the free surface; NaN when undefined"},
    {"q_mean", ObservableShape::per_sample, "", "q_inf", "", compute::q_mean,
     "q averaged over all slices (single-species slices count as 0)"},
    {"front", ObservableShape::per_sample, "m", "", "z_front", compute::front,
     "leading edge of the segregation wave in the small half (z < 0); NaN when there is none"},
    {"penetration", ObservableShape::per_sample, "m", "", "penetration", compute::penetration,
     "centre of the most negative slice whose large-volume share exceeds penetration_fraction; 0 = none"},
    {"q_excess_mean", ObservableShape::per_sample, "", "q_excess_inf", "", compute::q_excess_mean,
     "q_excess averaged over all slices"},
    {"q_floor_mean", ObservableShape::per_sample, "", "q_floor_inf", "", compute::q_floor_mean,
     "q_floor averaged over all slices: the q_mean of the same particles with shuffled species"},
    {"front_peak_z", ObservableShape::per_sample, "m", "", "peak_z", compute::front_peak_z,
     "centre of the slice of the small-half wave with the largest q_excess; NaN without a wave"},
    {"front_peak", ObservableShape::per_sample, "", "", "peak_q_excess", compute::front_peak,
     "q_excess at front_peak_z; NaN without a wave"},
    {"front_high", ObservableShape::per_sample, "m", "", "z_front_high", compute::front_high,
     "leading edge of the wave in the large half (z > 0); NaN when there is none"},
    {"front_high_peak_z", ObservableShape::per_sample, "m", "", "peak_z_high", compute::front_high_peak_z,
     "centre of the slice of the large-half wave with the largest q_excess; NaN without a wave"},
    {"front_high_peak", ObservableShape::per_sample, "", "", "peak_q_excess_high", compute::front_high_peak,
     "q_excess at front_high_peak_z; NaN without a wave"},
    {"mixing_index_slices", ObservableShape::per_sample, "", "mixing_index_inf", "", compute::mixing_index_slices,
     "contact mixing index pooled over the slices, each against its own shuffled expectation"},
    {"mixing_index_drum", ObservableShape::per_sample, "", "mixing_index_drum_inf", "", compute::mixing_index_drum,
     "contact mixing index of the whole drum against the drum's shuffled expectation (axial and radial)"},
    {"bed_height", ObservableShape::per_sample, "m", "", "", compute::bed_height,
     "height of the free surface above the drum axis, at the axis (x = 0); NaN when undefined"},
    {"interface_width", ObservableShape::per_sample, "m", "", "", compute::interface_width,
     "axial distance from where c_large first exceeds 0.1 to where it last falls below 0.9"},
    {"flowing_layer_thickness", ObservableShape::per_sample, "m", "", "", compute::flowing_layer_thickness,
     "depth below the free surface, through the axis, where the downslope velocity changes sign"},
    {"surface_speed", ObservableShape::per_sample, "m s-1", "", "", compute::surface_speed,
     "mean downslope velocity of the top particle layer through the axis; NaN when not resolved"},
    {"q_mean_v1", ObservableShape::per_sample, "", "", "", compute::q_mean_v1,
     "q_mean as schema 1 defined it (normalised by the larger of both cores), for comparison"},
    {"front_v1", ObservableShape::per_sample, "m", "", "z_front_v1", compute::front_v1,
     "the front as schema 1 defined it (most negative crossing of front_threshold by q_v1)"},
    {"n_small", ObservableShape::per_slice, "", "", "", compute::n_small,
     "small particles in the slice (by centre)"},
    {"n_large", ObservableShape::per_slice, "", "", "", compute::n_large,
     "large particles in the slice (by centre)"},
    {"q", ObservableShape::per_slice, "", "", "", compute::q,
     "radial segregation q of the slice, normalised by the perfect core of its own orientation, in [0, 1]"},
    {"q_floor", ObservableShape::per_slice, "", "", "", compute::q_floor,
     "mean q of the slice over `shuffles` random relabellings of its particles (the noise floor)"},
    {"q_floor_sd", ObservableShape::per_slice, "", "", "", compute::q_floor_sd,
     "standard deviation of q over those relabellings (the floor's spread)"},
    {"q_excess", ObservableShape::per_slice, "", "", "", compute::q_excess,
     "max(0, (q - q_floor) / (1 - q_floor)): segregation above the noise floor"},
    {"c_large", ObservableShape::per_slice, "", "", "", compute::c_large,
     "large-particle share of the slice's particle volume (0 in an empty slice)"},
    {"mixing_index", ObservableShape::per_slice, "", "", "", compute::mixing_index,
     "1 - unlike contacts / their shuffled expectation, contacts by midpoint; NaN without both species"},
    // clang-format on
};

inline constexpr std::size_t kObservableCount = std::size(kObservables);

// An entry of the registry, found by name at compile time: log[obs("q_mean")].
struct ObservableId {
  std::size_t index;
};

consteval ObservableId obs(std::string_view name) {
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].name == name) return {i};
  throw "no observable of this name in kObservables";  // a compile-time error
}

// Runtime lookup; kObservableCount when there is none.
inline std::size_t find_observable(std::string_view name) {
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].name == name) return i;
  return kObservableCount;
}

}  // namespace segwave
