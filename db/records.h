// Plain rows of the results database (schema in docs/database.md). SI units. A double that is
// NaN here is NULL in the database and null / empty in formatted output.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "analysis.h"

namespace segwave::db {

inline constexpr double kNull = std::numeric_limits<double>::quiet_NaN();

enum class RunStatus : int { pending, running, done, failed, interrupted };

const char* run_status_name(RunStatus status);
// Throws std::invalid_argument listing the allowed names.
RunStatus run_status_from_name(const std::string& name);

struct StudyRow {
  std::string name;
  std::string sweep_path;
  std::string sweep_text;   // the sweep file as read
  std::string created_at;   // UTC, ISO 8601 ("2024-05-01T12:00:00.000Z")
  std::string updated_at;
};

// One run: identity, parameters, status and progress. Observations live in other tables.
struct RunRow {
  std::string key;                 // run key (hash of the canonical parameters)
  double density_ratio = 0.0;      // rho_small / rho_large
  int64_t replica = 0;
  uint64_t seed = 0;               // scene.seed
  std::string axes_json = "{}";    // the sweep's extra axes of this run, a JSON object
  std::string params_text;         // canonical_text of the run's parameters
  RunStatus status = RunStatus::pending;
  std::string error;               // empty = none
  int64_t step = 0;                // steps done
  int64_t total_steps = 0;         // steps of the whole run
  double time = 0.0;               // simulated time reached [s]
  double duration = 0.0;           // simulated time of the whole run [s]
  double particle_steps_per_s = kNull;
  // Provenance and cost, from the run's newest checkpoint: the process that wrote it, and the
  // wall time of every worker process of the run up to it.
  double wall_seconds = kNull;         // wall-clock time spent on the run so far [s], settling included
  double settle_wall_seconds = kNull;  // of which placement and settling [s]
  std::string engine_version;
  std::string git_commit;
  std::string build_flags;
  std::string host;
  int64_t threads = 0;                 // OpenMP threads of the writer (0 = not recorded)
  std::string updated_at;          // UTC ISO 8601; empty: the database sets the current time
};

// Per-run results derived from the observation log at ingest (db/analysis.h).
struct SummaryRow {
  std::string run_key;
  // One per plateau observable of the registry (plateau_observables(), registry order): the
  // plateau mean with its standard and block errors. [0] is q_inf (of q_mean).
  std::vector<PlateauStats> plateau;
  double window_start = kNull;           // requested plateau window [s]; NaN end = open
  double window_end = kNull;
  int64_t window_samples = 0;            // samples averaged for q_inf
  double front_arrival_time = kNull;     // first sample time the small-half wave reaches the low end slice [s]
  double front_high_arrival_time = kNull;  // ... the large-half wave the high end slice [s]
  double penetration_max = kNull;        // furthest (most negative) penetration z over the run [m]
  int64_t samples = 0;                   // samples in the log
  double last_time = kNull;              // time of the last sample [s]

  const PlateauStats& q_inf() const { return plateau.at(0); }
  // The plateau statistics of the observable whose plateau name is `name` ("q_excess_inf");
  // throws std::out_of_range for another name.
  const PlateauStats& plateau_of(std::string_view name) const;
};

// Fig. 2: one row per density ratio, replicas of done runs averaged.
struct Fig2Row {
  double density_ratio = 0.0;
  double q_inf = kNull;          // mean of the runs' q_inf
  double q_inf_stderr = kNull;   // sd across runs / sqrt(runs) for >= 2 runs, else the run's own
  int64_t runs = 0;
  // The other plateau observables (plateau_observables() after q_mean), averaged the same way
  // over the runs where they are not NULL; empty = all NULL.
  std::vector<double> mean, standard_error;
};

// `study status`: a run with its progress and q_inf where known.
struct StatusRow {
  std::string key;
  double density_ratio = 0.0;
  int64_t replica = 0;
  RunStatus status = RunStatus::pending;
  int64_t step = 0;
  int64_t total_steps = 0;
  double time = 0.0;                     // [s]
  double duration = 0.0;                 // [s]
  double particle_steps_per_s = kNull;
  double q_inf = kNull;
  double q_inf_stderr = kNull;
  std::string error;
};

}  // namespace segwave::db
