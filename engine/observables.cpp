// Observables of a drum configuration. Exact definitions, defaults and edge cases:
// docs/observables.md. Within a slice every sum runs in id order and the floor's generator is
// seeded by (run seed, step, slice), so the per-slice results depend on the particles alone, not
// on their storage order; the free surface sums in particle order; contact counts are integers.
#include "observables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include "hash.h"
#include "number_text.h"
#include "param_table.h"
#include "rng.h"

namespace segwave {

namespace {

constexpr double kNaN = kNoValue;

double sphere_volume_of_radius(double r) { return 4.0 / 3.0 * std::numbers::pi * r * r * r; }

std::string number(double v) { return text17(v); }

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

// Q of the arrangement in which `inner_volume` of one species fills the rings from the axis
// outward and the other species the rest: sum_k |V_s,k - p0 V_k| with V_s,k the small volume.
double core_deviation(const std::vector<double>& volume, double inner_volume, bool inner_is_small, double p0) {
  double q = 0.0, remaining = inner_volume;
  for (std::size_t k = 0; k < volume.size(); ++k) {
    const double inner = std::min(volume[k], remaining);
    remaining -= inner;  // never negative: a - min(b, a) >= 0 in floating point too
    const double small = inner_is_small ? inner : volume[k] - inner;
    q += std::abs(small - p0 * volume[k]);
  }
  return q;
}

// Per ring small and large volume of one slice, and the volume-weighted sums of r_perp of
// each species (their ratio to the species volume is its mean radius).
struct RingContent {
  std::vector<double> small, large;
  double small_moment = 0.0, large_moment = 0.0;
  explicit RingContent(int rings) : small(rings, 0.0), large(rings, 0.0) {}
  void clear() {
    std::fill(small.begin(), small.end(), 0.0);
    std::fill(large.begin(), large.end(), 0.0);
    small_moment = large_moment = 0.0;
  }
  void add(bool is_small, int ring, double volume, double r_perp) {
    if (is_small) {
      small[ring] += volume;
      small_moment += volume * r_perp;
    } else {
      large[ring] += volume;
      large_moment += volume * r_perp;
    }
  }
};

struct SliceQ {
  double q = 0.0;     // normalised by the perfect core of the slice's own orientation
  double q_v1 = 0.0;  // normalised by the larger of the two perfect cores (schema 1)
};

// q of one slice with both species present.
SliceQ slice_q(const RingContent& c, std::vector<double>& volume) {
  const std::size_t K = c.small.size();
  double total_small = 0.0, total_large = 0.0;
  int occupied_rings = 0;
  for (std::size_t k = 0; k < K; ++k) {
    volume[k] = c.small[k] + c.large[k];
    total_small += c.small[k];
    total_large += c.large[k];
    occupied_rings += volume[k] > 0.0;
  }
  // With all volume in one ring (always so for rings = 1) no radial structure can be resolved:
  // Q and Q_seg are both round-off there. With two or more occupied rings Q_seg > 0.
  if (occupied_rings < 2) return {};
  const double p0 = total_small / (total_small + total_large);
  double q_actual = 0.0;
  for (std::size_t k = 0; k < K; ++k) q_actual += std::abs(c.small[k] - p0 * volume[k]);
  const double q_small_core = core_deviation(volume, total_small, true, p0);
  const double q_large_core = core_deviation(volume, total_large, false, p0);
  // Orientation: a small core when the small species' volume-weighted mean radius is the
  // smaller one (small_moment / total_small <= large_moment / total_large), else a large core.
  const bool small_inside = c.small_moment * total_large <= c.large_moment * total_small;
  const double q_seg = small_inside ? q_small_core : q_large_core;
  const double q_seg_v1 = std::max(q_small_core, q_large_core);
  // Clamp at 1: a non-contiguous arrangement (a shell of one species around a thin core of the
  // other) can exceed its reference.
  return {q_seg > 0.0 ? std::min(1.0, q_actual / q_seg) : 0.0, q_seg_v1 > 0.0 ? std::min(1.0, q_actual / q_seg_v1) : 0.0};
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

// Ordinary least squares over the points flagged in `use` (at least two, distinct x).
Line least_squares(const std::vector<double>& x, const std::vector<double>& y, const std::vector<char>& use) {
  double sx = 0.0, sy = 0.0;
  int n = 0;
  for (std::size_t j = 0; j < x.size(); ++j)
    if (use[j]) sx += x[j], sy += y[j], ++n;
  const double mx = sx / n, my = sy / n;
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t j = 0; j < x.size(); ++j)
    if (use[j]) sxy += (x[j] - mx) * (y[j] - my), sxx += (x[j] - mx) * (x[j] - mx);
  const double slope = sxy / sxx;
  return {my - slope * mx, slope};
}

// The axial range of the surface and flow measurements: away from the caps by two large
// diameters (at most L / 4 each side), where wall friction raises the surface.
double central_half_length(double drum_length, double d_large) {
  return 0.5 * drum_length - std::min(2.0 * d_large, 0.25 * drum_length);
}

double largest_radius(const SimulationState& s) {
  double r_max = 0.0;
  for (double r : s.radius) r_max = std::max(r_max, r);
  return r_max;
}

}  // namespace

void validate_observe(const ObservationSettings& o) {
  SimulationParams p;
  p.observe = o;
  for (const char* key : {"observe.segregation.shuffles", "observe.front.margin", "observe.front.min_excess"})
    check_param(*find_param(key), p);
}

uint64_t floor_seed(uint64_t run_seed, int64_t step, int slice) {
  const uint64_t words[3] = {run_seed, static_cast<uint64_t>(step), static_cast<uint64_t>(static_cast<int64_t>(slice))};
  return fnv1a(words, sizeof words);
}

SegregationProfile segregation_profile(const SimulationState& s, double drum_radius, double drum_length,
                                       const SegregationParams& p, uint64_t run_seed, int64_t step) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  require_positive("slice_width", p.slice_width);
  if (p.rings < 1 || p.rings > 10000)
    throw std::invalid_argument("observables: rings = " + std::to_string(p.rings) + ": must lie in [1, 10000]");
  if (p.min_species_count < 0)
    throw std::invalid_argument("observables: min_species_count = " + std::to_string(p.min_species_count) +
                                ": must be >= 0");
  if (p.shuffles < 2 || p.shuffles > 10000)
    throw std::invalid_argument("observables: shuffles = " + std::to_string(p.shuffles) + ": must lie in [2, 10000]");
  check_particle_arrays(s);

  const int n_slices = slice_count(drum_length, p.slice_width);
  const int K = p.rings;
  if (static_cast<double>(n_slices) * K > 1e8)
    throw std::invalid_argument("observables: " + std::to_string(n_slices) + " slices x " + std::to_string(K) +
                                " rings: at most 1e8 slice rings allowed");
  const double half_length = 0.5 * drum_length;

  SegregationProfile out;
  out.z.resize(n_slices);
  out.lo.resize(n_slices);
  out.hi.resize(n_slices);
  for (auto* v : {&out.q, &out.q_floor, &out.q_floor_sd, &out.q_excess, &out.q_v1, &out.large_volume_fraction})
    v->assign(n_slices, 0.0);
  out.n_small.assign(n_slices, 0);
  out.n_large.assign(n_slices, 0);
  out.two_species.assign(n_slices, 0);
  for (int i = 0; i < n_slices; ++i) {
    out.lo[i] = -half_length + i * p.slice_width;
    out.hi[i] = i == n_slices - 1 ? half_length : std::min(out.lo[i] + p.slice_width, half_length);
    out.z[i] = 0.5 * (out.lo[i] + out.hi[i]);
  }

  // Slice, ring and distance from the axis of each particle; members of each slice in id order.
  const std::size_t n = s.size();
  std::vector<int> slice_of(n), ring_of(n);
  std::vector<double> r_perp(n), volume_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = s.position[i];
    slice_of[i] = bin_index(x.z() + half_length, p.slice_width, n_slices);
    r_perp[i] = std::sqrt(x.x() * x.x() + x.y() * x.y());
    ring_of[i] = bin_index(r_perp[i] * K, drum_radius, K);  // r_perp / (R / K); r_perp >= R: outer ring
    volume_of[i] = sphere_volume_of_radius(s.radius[i]);
  }
  std::vector<std::size_t> members(n);
  std::iota(members.begin(), members.end(), std::size_t{0});
  std::sort(members.begin(), members.end(), [&](std::size_t a, std::size_t b) {
    return slice_of[a] != slice_of[b] ? slice_of[a] < slice_of[b] : s.id[a] < s.id[b];
  });

  RingContent content(K);
  std::vector<double> volume(K);
  std::vector<uint8_t> label;      // the floor's relabelled species, in member order
  std::vector<double> label_volume;
  std::vector<double> shuffled(p.shuffles);
  std::size_t begin = 0;
  for (int i = 0; i < n_slices; ++i) {
    std::size_t end = begin;
    while (end < n && slice_of[members[end]] == i) ++end;
    content.clear();
    for (std::size_t m = begin; m < end; ++m) {
      const std::size_t j = members[m];
      const bool small = s.species[j] == kSmall;
      content.add(small, ring_of[j], volume_of[j], r_perp[j]);
      ++(small ? out.n_small[i] : out.n_large[i]);
    }
    double total_small = 0.0, total_large = 0.0;
    for (int k = 0; k < K; ++k) total_small += content.small[k], total_large += content.large[k];
    const double total = total_small + total_large;
    out.large_volume_fraction[i] = total > 0.0 ? total_large / total : 0.0;
    out.two_species[i] = out.n_small[i] >= p.min_species_count && out.n_large[i] >= p.min_species_count &&
                         out.n_small[i] > 0 && out.n_large[i] > 0;
    if (out.two_species[i]) {
      const SliceQ sq = slice_q(content, volume);
      out.q[i] = sq.q;
      out.q_v1[i] = sq.q_v1;
      // The floor: q of the same positions with the labels (species and volume together)
      // permuted at random, `shuffles` times (Fisher-Yates, each permutation applied to the last).
      label.resize(end - begin);
      label_volume.resize(end - begin);
      for (std::size_t m = begin; m < end; ++m) {
        label[m - begin] = s.species[members[m]];
        label_volume[m - begin] = volume_of[members[m]];
      }
      Rng rng(floor_seed(run_seed, step, i));
      for (int t = 0; t < p.shuffles; ++t) {
        for (std::size_t a = label.size() - 1; a > 0; --a) {
          const std::size_t b = static_cast<std::size_t>(rng.next() % (a + 1));
          std::swap(label[a], label[b]);
          std::swap(label_volume[a], label_volume[b]);
        }
        content.clear();
        for (std::size_t m = begin; m < end; ++m) {
          const std::size_t j = members[m];
          content.add(label[m - begin] == kSmall, ring_of[j], label_volume[m - begin], r_perp[j]);
        }
        shuffled[t] = slice_q(content, volume).q;
      }
      double sum = 0.0;
      for (const double v : shuffled) sum += v;
      const double mean = sum / p.shuffles;
      double ss = 0.0;
      for (const double v : shuffled) ss += (v - mean) * (v - mean);
      out.q_floor[i] = mean;
      out.q_floor_sd[i] = std::sqrt(ss / (p.shuffles - 1));
      out.q_excess[i] = mean < 1.0 ? std::max(0.0, (out.q[i] - mean) / (1.0 - mean)) : 0.0;
    }
    begin = end;
  }
  double q_sum = 0.0, floor_sum = 0.0, excess_sum = 0.0, v1_sum = 0.0;
  for (int i = 0; i < n_slices; ++i) {
    q_sum += out.q[i];
    floor_sum += out.q_floor[i];
    excess_sum += out.q_excess[i];
    v1_sum += out.q_v1[i];
  }
  out.q_mean = q_sum / n_slices;
  out.q_floor_mean = floor_sum / n_slices;
  out.q_excess_mean = excess_sum / n_slices;
  out.q_v1_mean = v1_sum / n_slices;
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

SegregationWave segregation_wave(const SegregationProfile& profile, const FrontParams& p, HalfDrum side) {
  check_profile(profile, p);
  const std::size_t n = profile.z.size();
  for (const auto* v : {&profile.lo, &profile.hi, &profile.q_floor, &profile.q_floor_sd, &profile.q_excess})
    if (v->size() != n)
      throw std::invalid_argument("observables: profile edges or floor differ in length from its " +
                                  std::to_string(n) + " slices");
  if (!(std::isfinite(p.margin) && p.margin >= 0.0))
    throw std::invalid_argument("observables: margin = " + number(p.margin) + ": must be finite and >= 0");
  require_fraction("min_excess", p.min_excess);
  SegregationWave w;
  // The interface slice of this side: the last slice reaching below z = 0, or the first above.
  // An edge within round-off (1e-9 of the drum length) of z = 0 counts as on it: -L/2 + 7 w
  // need not be exactly 0 in floating point.
  if (n == 0) return {};
  const double tol = 1e-9 * (profile.hi[n - 1] - profile.lo[0]);
  long i0 = -1;
  if (side == HalfDrum::small_half) {
    for (std::size_t i = 0; i < n; ++i)
      if (profile.lo[i] < -tol) i0 = static_cast<long>(i);
  } else {
    for (std::size_t i = n; i-- > 0;)
      if (profile.hi[i] > tol) i0 = static_cast<long>(i);
  }
  if (i0 < 0) return w;
  const auto significant = [&](long i) {
    return profile.two_species[i] && profile.q[i] > profile.q_floor[i] + p.margin * profile.q_floor_sd[i] &&
           profile.q_excess[i] >= p.min_excess;
  };
  const long step = side == HalfDrum::small_half ? -1 : 1;
  long outer = -1, peak = -1;
  for (long i = i0; i >= 0 && i < static_cast<long>(n) && significant(i); i += step) {
    outer = i;
    if (peak < 0 || profile.q_excess[i] > profile.q_excess[peak]) peak = i;
    ++w.slices;
  }
  if (outer < 0) return w;
  w.peak_z = profile.z[peak];
  w.peak = profile.q_excess[peak];
  // The run's outermost slice is taken as filled to the fraction f of the peak's q_excess.
  const double f = std::min(1.0, profile.q_excess[outer] / profile.q_excess[peak]);
  if (side == HalfDrum::small_half) {
    const double inner = profile.hi[outer] < tol ? profile.hi[outer] : 0.0;
    w.edge = inner - f * (inner - profile.lo[outer]);
    w.at_cap = outer == 0;
  } else {
    const double inner = profile.lo[outer] > -tol ? profile.lo[outer] : 0.0;
    w.edge = inner + f * (profile.hi[outer] - inner);
    w.at_cap = outer == static_cast<long>(n) - 1;
  }
  return w;
}

double wave_front_v1(const SegregationProfile& profile, const FrontParams& p) {
  check_profile(profile, p);
  const std::vector<double>& q = profile.q_v1.size() == profile.z.size() ? profile.q_v1 : profile.q;
  const auto q_of = [&](std::size_t i) { return profile.two_species[i] ? q[i] : 0.0; };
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

NeighborList contact_list(const SimulationState& s, double drum_radius, double drum_length) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  check_particle_arrays(s);
  const double r_max = largest_radius(s);
  NeighborList list;
  if (!(r_max > 0.0)) {
    list.row_start.assign(s.size() + 1, 0);
    return list;
  }
  const CellGrid grid = make_grid(drum_radius, drum_length, 2.0 * r_max);
  build_neighbor_list(grid, s.position, s.radius, /*skin=*/0.0, /*threads=*/1, list);
  return list;
}

ContactStats contact_stats(const SimulationState& s, const NeighborList& list, double drum_radius,
                           double drum_length, const SegregationParams& p) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  require_positive("slice_width", p.slice_width);
  check_particle_arrays(s);
  if (list.row_of.size() != list.partner.size())
    throw std::invalid_argument("observables: neighbour list rows and partners differ in length");
  const int n_slices = slice_count(drum_length, p.slice_width);
  const double half_length = 0.5 * drum_length;
  // Per slice: contacts, their small and large ends, and the unlike ones; [n_slices] = drum.
  struct Counts {
    int64_t contacts = 0, small_ends = 0, large_ends = 0, unlike = 0;
  };
  std::vector<Counts> c(n_slices + 1);
  ContactStats out;
  for (std::size_t slot = 0; slot < list.partner.size(); ++slot) {
    const int i = list.row_of[slot], j = list.partner[slot];
    if (i < 0 || j < 0 || static_cast<std::size_t>(i) >= s.size() || static_cast<std::size_t>(j) >= s.size())
      throw std::invalid_argument("observables: neighbour list refers to particle beyond the state");
    const double reach = s.radius[i] + s.radius[j];
    const double d = (s.position[i] - s.position[j]).norm();
    if (!(d < reach)) continue;
    ++out.pair_contacts;
    out.max_overlap = std::max(out.max_overlap, (reach - d) / (2.0 * std::min(s.radius[i], s.radius[j])));
    const int smalls = (s.species[i] == kSmall) + (s.species[j] == kSmall);
    const int k = bin_index(0.5 * (s.position[i].z() + s.position[j].z()) + half_length, p.slice_width, n_slices);
    for (Counts* t : {&c[k], &c[n_slices]}) {
      ++t->contacts;
      t->small_ends += smalls;
      t->large_ends += 2 - smalls;
      t->unlike += smalls == 1;
    }
  }
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    const double r = s.radius[i];
    const double gaps[3] = {drum_radius - std::sqrt(x.x() * x.x() + x.y() * x.y()), x.z() + half_length,
                            half_length - x.z()};
    for (const double gap : gaps)
      if (r - gap > 0.0) {
        ++out.wall_contacts;
        out.max_overlap = std::max(out.max_overlap, (r - gap) / (2.0 * r));
      }
  }
  // Random pairing of D ends, D_s small: D_s D_l / (D - 1) unlike contacts expected.
  const auto expected = [](const Counts& t) {
    const int64_t ends = t.small_ends + t.large_ends;
    return ends > 1 ? static_cast<double>(t.small_ends) * static_cast<double>(t.large_ends) /
                          static_cast<double>(ends - 1)
                    : 0.0;
  };
  out.mixing_index.assign(n_slices, kNaN);
  double unlike_sum = 0.0, expected_sum = 0.0;
  for (int k = 0; k < n_slices; ++k) {
    const double e = expected(c[k]);
    if (!(e > 0.0)) continue;
    out.mixing_index[k] = 1.0 - static_cast<double>(c[k].unlike) / e;
    unlike_sum += static_cast<double>(c[k].unlike);
    expected_sum += e;
  }
  if (expected_sum > 0.0) out.mixing_index_slices = 1.0 - unlike_sum / expected_sum;
  if (const double e = expected(c[n_slices]); e > 0.0)
    out.mixing_index_drum = 1.0 - static_cast<double>(c[n_slices].unlike) / e;
  return out;
}

FreeSurface free_surface(const SimulationState& s, double drum_radius, double drum_length) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  check_particle_arrays(s);
  if (s.size() == 0) return {};
  const double d = 2.0 * largest_radius(s);  // large diameter: column width, bin length, outlier distance
  if (!(d > 0.0)) return {};

  // Central part: |x| < 0.7 R, axial range away from the caps by 2 d (at most L / 4 each side).
  const double x_half = 0.7 * drum_radius;
  const double z_half = central_half_length(drum_length, d);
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
  if (xs.size() < kMinColumns) return {};

  // Robust first line, then least squares over the columns within 1.5 d of it.
  const Line robust = theil_sen(xs, ys);
  std::vector<char> use(xs.size());
  std::size_t kept = 0;
  for (std::size_t j = 0; j < xs.size(); ++j) {
    use[j] = std::abs(ys[j] - (robust.intercept + robust.slope * xs[j])) <= 1.5 * d;
    kept += use[j];
  }
  if (kept < kMinColumns) return {};
  const Line fit = least_squares(xs, ys, use);
  return {fit.slope, fit.intercept};
}

double angle_of_repose(const SimulationState& s, double drum_radius, double drum_length) {
  return std::atan(std::abs(free_surface(s, drum_radius, drum_length).slope)) * 180.0 / std::numbers::pi;
}

FlowingLayer flowing_layer(const SimulationState& s, double drum_radius, double drum_length,
                           const FreeSurface& surface) {
  require_positive("drum_radius", drum_radius);
  require_positive("drum_length", drum_length);
  check_particle_arrays(s);
  if (s.velocity.size() != s.size() || !std::isfinite(surface.slope) || !std::isfinite(surface.intercept) ||
      surface.slope == 0.0)
    return {};
  double r_min = std::numeric_limits<double>::infinity();
  for (double r : s.radius) r_min = std::min(r_min, r);
  const double d_large = 2.0 * largest_radius(s), d_small = 2.0 * r_min;
  // Surface tangent t, upward normal n; the foot F of the perpendicular from the axis onto the
  // surface line; the downslope direction (the surface falls towards -x when the slope is > 0).
  const double alpha = std::atan(surface.slope);
  const double tx = std::cos(alpha), ty = std::sin(alpha);
  const double nx = -ty, ny = tx;
  const double fx = -surface.intercept * ty * tx, fy = surface.intercept - surface.intercept * ty * ty;
  const double down = surface.slope > 0.0 ? -1.0 : 1.0;  // along t
  const double z_half = central_half_length(drum_length, d_large);
  const double bin = 0.5 * d_small;
  const int n_bins = std::max(1, static_cast<int>(std::ceil(2.0 * drum_radius / bin)) + 1);
  std::vector<double> u_sum(n_bins, 0.0), depth_sum(n_bins, 0.0);
  std::vector<int64_t> count(n_bins, 0);
  double top_sum = 0.0, top_sq = 0.0;
  int64_t top_n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    if (!(std::abs(x.z()) <= z_half)) continue;
    const double rx = x.x() - fx, ry = x.y() - fy;
    if (!(std::abs(rx * tx + ry * ty) < d_large)) continue;  // the column: two large diameters wide
    const double depth = -(rx * nx + ry * ny);
    const double u = down * (s.velocity[i].x() * tx + s.velocity[i].y() * ty);
    if (depth < d_large) {
      top_sum += u;
      top_sq += u * u;
      ++top_n;
    }
    const int b = bin_index(depth, bin, n_bins);
    u_sum[b] += u;
    depth_sum[b] += depth;
    ++count[b];
  }
  if (top_n < 2) return {};
  const double mean = top_sum / static_cast<double>(top_n);
  const double var = std::max(0.0, (top_sq - top_sum * mean) / static_cast<double>(top_n - 1));
  const double standard_error = std::sqrt(var / static_cast<double>(top_n));
  // Resolved: the top layer moves downslope by more than three standard errors of its mean.
  if (!(mean > 3.0 * standard_error)) return {};
  FlowingLayer out;
  out.surface_speed = mean;
  // From the surface down: the first bin moving upslope (mean u <= 0) after one moving
  // downslope; the zero crossing between the two bins' mean depths.
  bool have_prev = false;
  double prev_depth = 0.0, prev_u = 0.0;
  for (int b = 0; b < n_bins; ++b) {
    if (count[b] == 0) continue;
    const double depth = depth_sum[b] / static_cast<double>(count[b]);
    const double u = u_sum[b] / static_cast<double>(count[b]);
    if (!have_prev && !(u > 0.0)) return out;  // the top bin does not flow downslope
    if (have_prev && !(u > 0.0)) {
      out.thickness = prev_depth + prev_u / (prev_u - u) * (depth - prev_depth);
      return out;
    }
    have_prev = true;
    prev_depth = depth;
    prev_u = u;
  }
  return out;
}

double interface_width(const SimulationState& s, double drum_length) {
  require_positive("drum_length", drum_length);
  check_particle_arrays(s);
  if (s.size() == 0) return kNaN;
  double r_min = std::numeric_limits<double>::infinity();
  for (double r : s.radius) r_min = std::min(r_min, r);
  if (!(r_min > 0.0)) return kNaN;
  const double bin = 0.5 * r_min;  // a quarter of the smaller diameter
  const double half_length = 0.5 * drum_length;
  const int n_bins = std::max(1, static_cast<int>(std::ceil(drum_length / bin * (1.0 - 1e-9))));
  std::vector<double> small(n_bins, 0.0), large(n_bins, 0.0);
  double any_small = 0.0, any_large = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double zc = s.position[i].z(), r = s.radius[i];
    const double a0 = std::max(zc - r, -half_length), b0 = std::min(zc + r, half_length);
    if (!(a0 < b0)) continue;
    std::vector<double>& to = s.species[i] == kSmall ? small : large;
    for (int k = bin_index(a0 + half_length, bin, n_bins); k <= bin_index(b0 + half_length, bin, n_bins); ++k) {
      const double lo = -half_length + k * bin, hi = k == n_bins - 1 ? half_length : lo + bin;
      const double a = std::max(a0, lo) - zc, b = std::min(b0, hi) - zc;
      if (!(a < b)) continue;
      // Volume of the sphere between the planes z = zc + a and z = zc + b.
      to[k] += std::numbers::pi * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0);
    }
    (s.species[i] == kSmall ? any_small : any_large) += 1.0;
  }
  if (any_small == 0.0 || any_large == 0.0) return kNaN;
  const auto centre = [&](int k) {
    const double lo = -half_length + k * bin;
    return 0.5 * (lo + (k == n_bins - 1 ? half_length : lo + bin));
  };
  const auto share = [&](int k) { return large[k] / (small[k] + large[k]); };
  const auto occupied = [&](int k) { return small[k] + large[k] > 0.0; };
  // First rise above 0.1 from the low cap, last fall below 0.9 from the high cap.
  double z_rise = kNaN, z_fall = kNaN;
  for (int k = 0, prev = -1; k < n_bins; ++k) {
    if (!occupied(k)) continue;
    if (share(k) > 0.1) {
      z_rise = prev < 0 ? centre(k)
                        : centre(prev) + (0.1 - share(prev)) / (share(k) - share(prev)) * (centre(k) - centre(prev));
      break;
    }
    prev = k;
  }
  for (int k = n_bins - 1, next = -1; k >= 0; --k) {
    if (!occupied(k)) continue;
    if (share(k) < 0.9) {
      z_fall = next < 0 ? centre(k)
                        : centre(next) - (share(next) - 0.9) / (share(next) - share(k)) * (centre(next) - centre(k));
      break;
    }
    next = k;
  }
  return z_fall - z_rise;
}

}  // namespace segwave
