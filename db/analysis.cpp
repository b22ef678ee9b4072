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

// The boundaries between the end slices and their neighbours: below the low one the wave is in
// the low end slice, above the high one in the high end slice. Slices are of equal width but
// the last (docs/observables.md), so the width is that of the first.
struct EndBoundaries {
  double low = kNaN, high = kNaN;
};
EndBoundaries end_boundaries(const std::vector<double>& z) {
  if (z.empty()) return {};
  if (z.size() == 1) return {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  const double half = 0.5 * (z[1] - z[0]);
  return {z[0] + half, z[z.size() - 2] + half};
}

}  // namespace

PlateauStats plateau_average(const std::vector<double>& time, const std::vector<double>& values, double start,
                             double end) {
  if (std::isnan(start) || std::isnan(end) || start > end)
    throw std::invalid_argument("plateau window [" + std::to_string(start) + ", " + std::to_string(end) +
                                "]: needs start <= end");
  const std::size_t n = std::min(time.size(), values.size());
  // Tolerance: 1 % of the smallest spacing between successive samples.
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < n; ++i) spacing = std::min(spacing, time[i] - time[i - 1]);
  const double tol = std::isfinite(spacing) && spacing > 0 ? 0.01 * spacing : 0.0;

  std::vector<double> kept;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = time[i];
    if (t >= start - tol && t <= end + tol && std::isfinite(values[i])) kept.push_back(values[i]);
  }
  PlateauStats s;
  s.samples = static_cast<int64_t>(kept.size());
  if (kept.empty()) return s;
  s.mean = mean_of(kept, 0, kept.size());
  if (kept.size() >= 2) s.standard_error = sample_sd(kept, s.mean) / std::sqrt(static_cast<double>(kept.size()));
  if (kept.size() >= 4) {
    const std::size_t blocks = static_cast<std::size_t>(std::floor(std::sqrt(static_cast<double>(kept.size()))));
    const std::size_t per_block = kept.size() / blocks;
    // The samples left over are dropped at the window's start, furthest from the plateau.
    const std::size_t first = kept.size() - blocks * per_block;
    std::vector<double> block_means;
    for (std::size_t b = 0; b < blocks; ++b)
      block_means.push_back(mean_of(kept, first + b * per_block, first + (b + 1) * per_block));
    const double grand = mean_of(block_means, 0, blocks);
    s.block_standard_error = sample_sd(block_means, grand) / std::sqrt(static_cast<double>(blocks));
  }
  return s;
}

PlateauStats plateau_average(const ObservationLog& log, double start, double end) {
  return plateau_average(log.time, log[obs("q_mean")], start, end);
}

const std::vector<std::size_t>& plateau_observables() {
  static const std::vector<std::size_t> list = [] {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < kObservableCount; ++i)
      if (!kObservables[i].plateau.empty()) out.push_back(i);
    return out;
  }();
  return list;
}

std::vector<PlateauStats> plateau_averages(const ObservationLog& log, const PlateauWindow& w) {
  std::vector<PlateauStats> out;
  for (const std::size_t i : plateau_observables()) out.push_back(plateau_average(log.time, log.columns[i], w.start, w.end));
  return out;
}

double front_arrival_time(const ObservationLog& log) {
  const double boundary = end_boundaries(log.slice_z).low;
  const std::vector<double>& front = log[obs("front")];
  const std::size_t n = std::min(log.time.size(), front.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(front[i]) && front[i] < boundary) return log.time[i];
  return kNaN;
}

double front_high_arrival_time(const ObservationLog& log) {
  const double boundary = end_boundaries(log.slice_z).high;
  const std::vector<double>& front = log[obs("front_high")];
  const std::size_t n = std::min(log.time.size(), front.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(front[i]) && front[i] > boundary) return log.time[i];
  return kNaN;
}

double penetration_max(const ObservationLog& log) {
  double furthest = kNaN;
  for (const double p : log[obs("penetration")])
    if (std::isfinite(p) && !(p >= furthest)) furthest = p;  // !(p >= NaN) takes the first
  return furthest;
}

}  // namespace segwave::db
