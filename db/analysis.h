// Per-run results from an observation log: q_inf over the plateau window with its standard
// errors, the time the wave front reaches the end cap, the furthest penetration. Pure functions;
// definitions in docs/database.md ("Summary").
#pragma once

#include <cstdint>
#include <limits>

#include "state.h"

namespace segwave::db {

// Plateau window [start, end] in simulated time [s], inclusive. end = +inf: to the last sample.
struct PlateauWindow {
  double start = 0.0;
  double end = std::numeric_limits<double>::infinity();
};

struct PlateauStats {
  double mean = std::numeric_limits<double>::quiet_NaN();   // q_inf; NaN when no sample
  // Sample sd / sqrt(n); NaN for n < 2. Successive samples are correlated: an underestimate.
  double standard_error = std::numeric_limits<double>::quiet_NaN();
  // sd of the means of B = floor(sqrt(n)) equal blocks / sqrt(B); NaN for n < 4.
  double block_standard_error = std::numeric_limits<double>::quiet_NaN();
  int64_t samples = 0;   // samples averaged
};

// Mean of q_mean over the samples whose time lies in the window (samples are equally spaced in
// time, so this is the time average). A sample counts when within 1 % of the smallest sample
// spacing of the window: sample times are whole steps and can miss the nominal time by dt / 2.
// Non-finite q_mean samples are skipped. Throws std::invalid_argument for start > end or NaN.
PlateauStats plateau_average(const ObservationLog& log, double start, double end);
inline PlateauStats plateau_average(const ObservationLog& log, const PlateauWindow& w) {
  return plateau_average(log, w.start, w.end);
}

// First sample time at which the wave front has reached the end-cap slice (front <= the centre
// of slice 0, which is where engine/observables' wave_front puts a front that reaches it); NaN if
// never or when the log has no slices.
double front_arrival_time(const ObservationLog& log);

// Furthest reach of large particles into the small half: the smallest penetration z over all
// samples [m] (0 when they never penetrate; NaN when the log has no finite sample).
double penetration_max(const ObservationLog& log);

// Throws std::invalid_argument naming the column when the log's columns disagree in length.
void check_log(const ObservationLog& log);

}  // namespace segwave::db
