// Per-run results from an observation log: the plateau means of the registry's plateau
// observables (q_inf and the others) with their standard errors, the times the wave fronts reach
// the end caps, the furthest penetration. Pure functions; definitions in docs/database.md
// ("Per-run results").
#pragma once

#include <cstdint>
#include <limits>
#include <string_view>
#include <vector>

#include "observations.h"
#include "state.h"

namespace segwave::db {

// Plateau window [start, end] in simulated time [s], inclusive. end = +inf: to the last sample.
struct PlateauWindow {
  double start = 0.0;
  double end = std::numeric_limits<double>::infinity();
};

struct PlateauStats {
  double mean = std::numeric_limits<double>::quiet_NaN();   // e.g. q_inf; NaN when no sample
  // Sample sd / sqrt(n); NaN for n < 2. Successive samples are correlated: an underestimate.
  double standard_error = std::numeric_limits<double>::quiet_NaN();
  // sd of the means of B = floor(sqrt(n)) equal blocks / sqrt(B); NaN for n < 4.
  double block_standard_error = std::numeric_limits<double>::quiet_NaN();
  int64_t samples = 0;   // samples averaged
};

// Mean of `values` over the samples whose time lies in the window (samples are equally spaced
// in time, so this is the time average). A sample counts when within 1 % of the smallest sample
// spacing of the window: sample times are whole steps and can miss the nominal time by dt / 2.
// Non-finite values are skipped. Throws std::invalid_argument for start > end or NaN.
PlateauStats plateau_average(const std::vector<double>& time, const std::vector<double>& values, double start,
                             double end);
// q_inf: the plateau mean of q_mean.
PlateauStats plateau_average(const ObservationLog& log, double start, double end);
inline PlateauStats plateau_average(const ObservationLog& log, const PlateauWindow& w) {
  return plateau_average(log, w.start, w.end);
}

// The registry entries with a plateau name (q_mean -> q_inf, ...), in registry order.
const std::vector<std::size_t>& plateau_observables();
// Their plateau statistics, in that order.
std::vector<PlateauStats> plateau_averages(const ObservationLog& log, const PlateauWindow& w);

// First sample time at which the small-half wave reaches the end slice at the low cap (its
// leading edge lies in that slice, below the boundary to the next one); NaN if never or when the
// log has no slices. front_high_arrival_time: the large-half wave at the high cap.
double front_arrival_time(const ObservationLog& log);
double front_high_arrival_time(const ObservationLog& log);

// Furthest reach of large particles into the small half: the smallest penetration z over all
// samples [m] (0 when they never penetrate; NaN when the log has no finite sample).
double penetration_max(const ObservationLog& log);

// The engine's check (engine/observations.h): column lengths, finite times and slice centres.
using segwave::check_log;

}  // namespace segwave::db
