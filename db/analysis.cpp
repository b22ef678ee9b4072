#include "analysis.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace segwave::db {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Sample standard deviation (n - 1) of v, summed in order.
double sample_sd(const std::vector<double>& v, double mean) {
  double ss = 0.0;
  for (const double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

double mean_of(const std::vector<double>& v, std::size_t begin, std::size_t end) {
  double sum = 0.0;
  for (std::size_t i = begin; i < end; ++i) sum += v[i];
  return sum / static_cast<double>(end - begin);
}

}  // namespace

void check_log(const ObservationLog& log) {
  const std::size_t n = log.samples();
  const auto need = [&](const char* name, std::size_t size, std::size_t expected) {
    if (size != expected)
      throw std::invalid_argument(std::string("observation log: column ") + name + " has " + std::to_string(size) +
                                  " entries, expected " + std::to_string(expected));
  };
  need("step", log.step.size(), n);
  need("kinetic_energy", log.kinetic_energy.size(), n);
  need("max_overlap", log.max_overlap.size(), n);
  need("contacts_per_particle", log.contacts_per_particle.size(), n);
  need("wall_contacts_per_particle", log.wall_contacts_per_particle.size(), n);
  need("angle_of_repose", log.angle_of_repose.size(), n);
  need("q_mean", log.q_mean.size(), n);
  need("front", log.front.size(), n);
  need("penetration", log.penetration.size(), n);
  need("q (samples x slices)", log.q.size(), n * log.slices());
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(log.time[i]))
      throw std::invalid_argument("observation log: sample " + std::to_string(i) + " has a non-finite time");
  for (std::size_t k = 0; k < log.slices(); ++k)
    if (!std::isfinite(log.slice_z[k]))
      throw std::invalid_argument("observation log: slice " + std::to_string(k) + " has a non-finite z");
}

PlateauStats plateau_average(const ObservationLog& log, double start, double end) {
  if (std::isnan(start) || std::isnan(end) || start > end)
    throw std::invalid_argument("plateau window [" + std::to_string(start) + ", " + std::to_string(end) +
                                "]: needs start <= end");
  const std::size_t n = std::min(log.time.size(), log.q_mean.size());
  // Tolerance: 1 % of the smallest spacing between successive samples.
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < n; ++i) spacing = std::min(spacing, log.time[i] - log.time[i - 1]);
  const double tol = std::isfinite(spacing) && spacing > 0 ? 0.01 * spacing : 0.0;

  std::vector<double> values;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = log.time[i];
    if (t >= start - tol && t <= end + tol && std::isfinite(log.q_mean[i])) values.push_back(log.q_mean[i]);
  }
  PlateauStats s;
  s.samples = static_cast<int64_t>(values.size());
  if (values.empty()) return s;
  s.mean = mean_of(values, 0, values.size());
  if (values.size() >= 2) s.standard_error = sample_sd(values, s.mean) / std::sqrt(static_cast<double>(values.size()));
  if (values.size() >= 4) {
    const std::size_t blocks = static_cast<std::size_t>(std::floor(std::sqrt(static_cast<double>(values.size()))));
    const std::size_t per_block = values.size() / blocks;
    // The samples left over are dropped at the window's start, furthest from the plateau.
    const std::size_t first = values.size() - blocks * per_block;
    std::vector<double> block_means;
    for (std::size_t b = 0; b < blocks; ++b)
      block_means.push_back(mean_of(values, first + b * per_block, first + (b + 1) * per_block));
    const double grand = mean_of(block_means, 0, blocks);
    s.block_standard_error = sample_sd(block_means, grand) / std::sqrt(static_cast<double>(blocks));
  }
  return s;
}

double front_arrival_time(const ObservationLog& log) {
  if (log.slice_z.empty()) return kNaN;
  const double end_slice = log.slice_z.front();
  const std::size_t n = std::min(log.time.size(), log.front.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(log.front[i]) && log.front[i] <= end_slice) return log.time[i];
  return kNaN;
}

double penetration_max(const ObservationLog& log) {
  double furthest = kNaN;
  for (const double p : log.penetration)
    if (std::isfinite(p) && !(p >= furthest)) furthest = p;  // !(p >= NaN) takes the first
  return furthest;
}

}  // namespace segwave::db
