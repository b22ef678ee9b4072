// Observables of a drum state. Exact definitions, defaults and edge cases: docs/observables.md.
// Every sum runs in particle order or in slice / ring / column order, so the results depend on
// nothing but the particle arrays and their order.
#include "observables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace segwave {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double sphere_volume(double r) { return 4.0 / 3.0 * std::numbers::pi * r * r * r; }

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void require_positive(const char* key, double v) {
  if (!(std::isfinite(v) && v > 0.0))
    throw std::invalid_argument(std::string("observables: ") + key + " = " + number(v) +
                                ": must be finite and > 0");
}

void require_fraction(const char* key, double v) {
  if (!(v >= 0.0 && v <= 1.0))
    throw std::invalid_argument(std::string("observables: ") + key + " = " + number(v) + ": must lie in [0, 1]");
}

void check_particle_arrays(const SimulationState& s) {
  const std::size_t n = s.size();
  if (s.species.size() != n || s.radius.size() != n || s.position.size() != n)
    throw std::invalid_argument("observables: particle arrays differ in length (id " + std::to_string(n) +
                                ", species " + std::to_string(s.species.size()) + ", radius " +
                                std::to_string(s.radius.size()) + ", position " +
                                std::to_string(s.position.size()) + ")");
  for (std::size_t i = 0; i < n; ++i)
    if (s.species[i] != kSmall && s.species[i] != kLarge)
      throw std::invalid_argument("observables: species[" + std::to_string(i) + "] = " +
                                  std::to_string(int(s.species[i])) + ": must be 0 (small) or 1 (large)");
}

// ceil(length / width), forgiving round-off: 0.070 / 0.005 = 14.000000000000002 gives 14 slices.
int slice_count(double length, double width) {
  const double ratio = length / width;
  if (ratio > 1e6)
    throw std::invalid_argument("observables: slice_width = " + number(width) + " gives " + number(ratio) +
                                " slices of the drum length " + number(length) + ": at most 1e6 allowed");
  return std::max(1, static_cast<int>(std::ceil(ratio * (1.0 - 1e-9))));
}

// Bin index floor(offset / width), clamped into [0, count - 1].
int bin_index(double offset, double width, int count) {
  const double f = std::floor(offset / width);
  if (!(f >= 0.0)) return 0;  // also NaN positions land in bin 0 rather than out of range
  return f >= count ? count - 1 : static_cast<int>(f);
}

// sum_k |V_s,k - p0 V_k| over the rings of one slice.
double deviation_sum(const std::vector<double>& small_in_ring, const std::vector<double>& volume_in_ring, double p0) {
  double q = 0.0;
  for (std::size_t k = 0; k < volume_in_ring.size(); ++k) q += std::abs(small_in_ring[k] - p0 * volume_in_ring[k]);
  return q;
}

// Ring contents of the arrangement in which `inner_volume` fills the ring volumes from the axis
// outward; returns the share of each ring that this inner volume takes.
std::vector<double> fill_from_axis(const std::vector<double>& volume_in_ring, double inner_volume) {
  std::vector<double> inner(volume_in_ring.size());
  double remaining = inner_volume;
  for (std::size_t k = 0; k < volume_in_ring.size(); ++k) {
    inner[k] = std::min(volume_in_ring[k], remaining);
    remaining -= inner[k];  // never negative: a - min(b, a) >= 0 in floating point too
  }
  return inner;
}

// q of one slice from its per-ring small and large volumes (both species present).
double slice_q(const std::vector<double>& small_in_ring, const std::vector<double>& large_in_ring) {
  const std::size_t K = small_in_ring.size();
  std::vector<double> volume(K);
  double total_small = 0.0, total_large = 0.0;
  int occupied_rings = 0;
  for (std::size_t k = 0; k < K; ++k) {
    volume[k] = small_in_ring[k] + large_in_ring[k];
    total_small += small_in_ring[k];
    total_large += large_in_ring[k];
    occupied_rings += volume[k] > 0.0;
  }
  // With all volume in one ring (always so for rings = 1) no radial structure can be resolved:
  // Q and Q_seg are both round-off there. With two or more occupied rings Q_seg > 0.
  if (occupied_rings < 2) return 0.0;
  const double p0 = total_small / (total_small + total_large);
  const double q_actual = deviation_sum(small_in_ring, volume, p0);
  // Perfectly segregated references: the small volume filling the rings from the axis outward
  // (a core of small particles), and the mirror, the large volume from the axis outward.
  const double q_small_core = deviation_sum(fill_from_axis(volume, total_small), volume, p0);
  std::vector<double> small_outside = fill_from_axis(volume, total_large);
  for (std::size_t k = 0; k < K; ++k) small_outside[k] = volume[k] - small_outside[k];
  const double q_large_core = deviation_sum(small_outside, volume, p0);
  const double q_seg = std::max(q_small_core, q_large_core);
  // Clamp at 1: a non-contiguous arrangement (a shell of one species around a thin core of the
  // other) can exceed both references.
  return q_seg > 0.0 ? std::min(1.0, q_actual / q_seg) : 0.0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Line {
  double intercept, slope;
};

// Theil-Sen line: median of the pairwise slopes, median intercept. Robust to up to ~29 %
// outliers; x must be strictly increasing.
Line theil_sen(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> slopes;
  for (std::size_t j = 0; j < x.size(); ++j)
    for (std::size_t k = j + 1; k < x.size(); ++k) slopes.push_back((y[k] - y[j]) / (x[k] - x[j]));
  const double slope = median(slopes);
  std::vector<double> intercepts(x.size());
  for (std::size_t j = 0; j < x.size(); ++j) intercepts[j] = y[j] - slope * x[j];
  return {median(intercepts), slope};
}

// Ordinary least squares slope over the points flagged in `use` (at least two, distinct x).
double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y, const std::vector<char>& use) {
  double sx = 0.0, sy = 0.0;
  int n = 0;
  for (std::size_t j = 0; j < x.size(); ++j)
    if (use[j]) sx += x[j], sy += y[j], ++n;
  const double mx = sx / n, my = sy / n;
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t j = 0; j < x.size(); ++j)
    if (use[j]) sxy += (x[j] - mx) * (y[j] - my), sxx += (x[j] - mx) * (x[j] - mx);
  return sxy / sxx;
}

}  // namespace

SegregationProfile segregation_profile(const SimulationState& s, double drum_radius, double drum_length,
                                       const SegregationParams& p) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  require_positive("slice_width", p.slice_width);
  if (p.rings < 1 || p.rings > 10000)
    throw std::invalid_argument("observables: rings = " + std::to_string(p.rings) + ": must lie in [1, 10000]");
  if (p.min_species_count < 0)
    throw std::invalid_argument("observables: min_species_count = " + std::to_string(p.min_species_count) +
                                ": must be >= 0");
  check_particle_arrays(s);

  const int n_slices = slice_count(drum_length, p.slice_width);
  const int K = p.rings;
  if (static_cast<double>(n_slices) * K > 1e8)
    throw std::invalid_argument("observables: " + std::to_string(n_slices) + " slices x " + std::to_string(K) +
                                " rings: at most 1e8 slice rings allowed");
  const double half_length = 0.5 * drum_length;

  SegregationProfile out;
  out.z.resize(n_slices);
  out.q.assign(n_slices, 0.0);
  out.n_small.assign(n_slices, 0);
  out.n_large.assign(n_slices, 0);
  out.two_species.assign(n_slices, 0);
  out.large_volume_fraction.assign(n_slices, 0.0);
  for (int i = 0; i < n_slices; ++i) {
    const double lo = -half_length + i * p.slice_width;
    const double hi = i == n_slices - 1 ? half_length : std::min(lo + p.slice_width, half_length);
    out.z[i] = 0.5 * (lo + hi);
  }

  // Per slice and ring: small and large particle volume, in particle order.
  std::vector<double> small_volume(static_cast<std::size_t>(n_slices) * K, 0.0);
  std::vector<double> large_volume(static_cast<std::size_t>(n_slices) * K, 0.0);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    const int slice = bin_index(x.z() + half_length, p.slice_width, n_slices);
    const double r_perp = std::sqrt(x.x() * x.x() + x.y() * x.y());
    const int ring = bin_index(r_perp * K, drum_radius, K);  // r_perp / (R / K); r_perp >= R: outer ring
    const std::size_t cell = static_cast<std::size_t>(slice) * K + ring;
    const double v = sphere_volume(s.radius[i]);
    if (s.species[i] == kSmall) {
      small_volume[cell] += v;
      ++out.n_small[slice];
    } else {
      large_volume[cell] += v;
      ++out.n_large[slice];
    }
  }

  std::vector<double> vs(K), vl(K);
  double q_sum = 0.0;
  for (int i = 0; i < n_slices; ++i) {
    double total_small = 0.0, total_large = 0.0;
    for (int k = 0; k < K; ++k) {
      vs[k] = small_volume[static_cast<std::size_t>(i) * K + k];
      vl[k] = large_volume[static_cast<std::size_t>(i) * K + k];
      total_small += vs[k];
      total_large += vl[k];
    }
    const double total = total_small + total_large;
    out.large_volume_fraction[i] = total > 0.0 ? total_large / total : 0.0;
    out.two_species[i] = out.n_small[i] >= p.min_species_count && out.n_large[i] >= p.min_species_count &&
                         out.n_small[i] > 0 && out.n_large[i] > 0;
    if (out.two_species[i]) out.q[i] = slice_q(vs, vl);
    q_sum += out.q[i];
  }
  out.q_mean = q_sum / n_slices;
  return out;
}

namespace {
void check_profile(const SegregationProfile& profile, const FrontParams& p) {
  const std::size_t n = profile.z.size();
  if (profile.q.size() != n || profile.two_species.size() != n || profile.large_volume_fraction.size() != n)
    throw std::invalid_argument("observables: profile arrays differ in length (z " + std::to_string(n) + ", q " +
                                std::to_string(profile.q.size()) + ", two_species " +
                                std::to_string(profile.two_species.size()) + ", large_volume_fraction " +
                                std::to_string(profile.large_volume_fraction.size()) + ")");
  for (std::size_t i = 1; i < n; ++i)
    if (!(profile.z[i] > profile.z[i - 1]))
      throw std::invalid_argument("observables: profile z[" + std::to_string(i) + "] = " + number(profile.z[i]) +
                                  ": slice centres must be strictly ascending");
  require_fraction("threshold", p.threshold);
  require_fraction("penetration_fraction", p.penetration_fraction);
}
}  // namespace

double wave_front(const SegregationProfile& profile, const FrontParams& p) {
  check_profile(profile, p);
  const auto q_of = [&](std::size_t i) { return profile.two_species[i] ? profile.q[i] : 0.0; };
  for (std::size_t i = 0; i < profile.z.size() && profile.z[i] < 0.0; ++i) {
    if (!(q_of(i) > p.threshold)) continue;
    if (i == 0) return profile.z[0];
    // Outer neighbour is at or below the threshold (else it would have been found first).
    const double q_out = q_of(i - 1), q_in = q_of(i);
    const double t = (p.threshold - q_out) / (q_in - q_out);
    return profile.z[i - 1] + t * (profile.z[i] - profile.z[i - 1]);
  }
  return kNaN;
}

double penetration_depth(const SegregationProfile& profile, const FrontParams& p) {
  check_profile(profile, p);
  for (std::size_t i = 0; i < profile.z.size() && profile.z[i] < 0.0; ++i)
    if (profile.large_volume_fraction[i] > p.penetration_fraction) return profile.z[i];
  return 0.0;
}

double angle_of_repose(const SimulationState& s, double drum_radius, double drum_length) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  check_particle_arrays(s);
  if (s.size() == 0) return kNaN;

  double r_max = 0.0;
  for (double r : s.radius) r_max = std::max(r_max, r);
  const double d = 2.0 * r_max;  // large diameter: column width, bin length, outlier distance
  if (!(d > 0.0)) return kNaN;

  // Central part: |x| < 0.7 R, axial range away from the caps by 2 d (at most L / 4 each side).
  const double x_half = 0.7 * drum_radius;
  const double z_half = 0.5 * drum_length - std::min(2.0 * d, 0.25 * drum_length);
  const int n_columns = std::max(5, static_cast<int>(std::floor(2.0 * x_half / d)));
  const int n_bins = std::max(1, static_cast<int>(std::floor(2.0 * z_half / d)));
  const double column_width = 2.0 * x_half / n_columns, bin_length = 2.0 * z_half / n_bins;

  // Highest surface point y + r in each (column, axial bin) cell.
  const double kEmpty = -std::numeric_limits<double>::infinity();
  std::vector<double> top(static_cast<std::size_t>(n_columns) * n_bins, kEmpty);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    if (!(std::abs(x.x()) < x_half && std::abs(x.z()) <= z_half)) continue;
    const int c = bin_index(x.x() + x_half, column_width, n_columns);
    const int b = bin_index(x.z() + z_half, bin_length, n_bins);
    double& t = top[static_cast<std::size_t>(c) * n_bins + b];
    t = std::max(t, x.y() + s.radius[i]);
  }

  // Column height: median over its occupied bins, the column counting when at least half of its
  // bins are occupied (a column holding only a few flying particles does not).
  std::vector<double> xs, ys;
  for (int c = 0; c < n_columns; ++c) {
    std::vector<double> tops;
    for (int b = 0; b < n_bins; ++b)
      if (top[static_cast<std::size_t>(c) * n_bins + b] != kEmpty) tops.push_back(top[static_cast<std::size_t>(c) * n_bins + b]);
    if (2 * static_cast<int>(tops.size()) < n_bins || tops.empty()) continue;
    xs.push_back(-x_half + (c + 0.5) * column_width);
    ys.push_back(median(tops));
  }
  constexpr std::size_t kMinColumns = 5;
  if (xs.size() < kMinColumns) return kNaN;

  // Robust first line, then least squares over the columns within 1.5 d of it.
  const Line robust = theil_sen(xs, ys);
  std::vector<char> use(xs.size());
  std::size_t kept = 0;
  for (std::size_t j = 0; j < xs.size(); ++j) {
    use[j] = std::abs(ys[j] - (robust.intercept + robust.slope * xs[j])) <= 1.5 * d;
    kept += use[j];
  }
  if (kept < kMinColumns) return kNaN;
  return std::atan(std::abs(least_squares_slope(xs, ys, use))) * 180.0 / std::numbers::pi;
}

}  // namespace segwave
