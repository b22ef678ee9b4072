// Unit tests of the segregation measures of issue 9 (docs/observables.md): q normalised by the
// slice's own orientation, the measured noise floor and q_excess, the segregation wave, the
// contact mixing index, c_large; on synthetic slices and drums whose answer is known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "drum_state_helpers.h"
#include "observables.h"
#include "rng.h"

using namespace segwave;
using namespace segwave::drum_test;

namespace {

double volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

// A random point of the lower half disc of radius `reach` (uniform in area), z in [z_lo, z_lo + w).
Vec3 random_point(Rng& rng, double reach, double z_lo, double width) {
  const double r = reach * std::sqrt(rng.uniform()), phi = -kPi * rng.uniform();
  return at(r, phi, z_lo + width * rng.uniform());
}

// One 5 mm slice of a half-filled paper drum: n particles at random, n_small of them small, in
// shuffled order; centres one own radius inside the mantle.
SimulationState random_slice(uint64_t seed, int n, int n_small, double z_lo = 0.0, double width = 0.005) {
  Rng rng(seed);
  std::vector<uint8_t> species(n, kLarge);
  std::fill(species.begin(), species.begin() + n_small, kSmall);
  for (int i = n - 1; i > 0; --i) std::swap(species[i], species[rng.next() % (i + 1)]);
  SimulationState s;
  for (int i = 0; i < n; ++i) {
    const double r = species[i] == kSmall ? kRs : kRl;
    add(s, species[i], r, random_point(rng, kR - r, z_lo, width));
  }
  return s;
}

SegregationParams one_slice(int rings, double width = 0.005) {
  SegregationParams p;
  p.slice_width = width;
  p.rings = rings;
  p.min_species_count = 1;
  return p;
}

// A perfect core in one slice of K rings: ring k holds particle volume close to (2k + 1) units
// (a half-filled drum's ring areas), the inner species filling the rings from the axis outward,
// the boundary ring shared, the outer rings of the other species only; p0 is the small share.
SimulationState perfect_core(int inner_species, double p0, int K) {
  const double unit = 60.0 * volume(kRs);
  const double v_in = volume(inner_species == kSmall ? kRs : kRl), v_out = volume(inner_species == kSmall ? kRl : kRs);
  double total = 0.0;
  for (int k = 0; k < K; ++k) total += (2 * k + 1) * unit;
  double inner_left = (inner_species == kSmall ? p0 : 1.0 - p0) * total;
  SimulationState s;
  for (int k = 0; k < K; ++k) {
    const double ring = (2 * k + 1) * unit;
    // Rings wholly inside hold the inner species only; the boundary ring both; outside the other.
    const bool whole = inner_left >= ring;
    const int n_in = static_cast<int>(std::lround(std::min(ring, inner_left) / v_in));
    inner_left = whole ? inner_left - n_in * v_in : 0.0;
    const int n_out = whole ? 0 : static_cast<int>(std::lround(std::max(0.0, ring - n_in * v_in) / v_out));
    const double r = (k + 0.5) * kR / K;
    for (int j = 0; j < n_in; ++j)
      add(s, inner_species, inner_species == kSmall ? kRs : kRl, at(r, -kPi * (j + 0.5) / n_in, 0.001));
    for (int j = 0; j < n_out; ++j)
      add(s, 1 - inner_species, inner_species == kSmall ? kRl : kRs, at(r, -kPi * (j + 0.3) / n_out, 0.002));
  }
  return s;
}

// The same particles in another storage order (ids go with them).
SimulationState permuted(const SimulationState& s, uint64_t seed) {
  SimulationState p = s;
  Rng rng(seed);
  for (std::size_t i = p.size() - 1; i > 0; --i) {
    const std::size_t j = rng.next() % (i + 1);
    std::swap(p.id[i], p.id[j]);
    std::swap(p.species[i], p.species[j]);
    std::swap(p.radius[i], p.radius[j]);
    std::swap(p.position[i], p.position[j]);
  }
  return p;
}

double small_share(const SimulationState& s) {
  double small = 0.0, all = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    all += volume(s.radius[i]);
    if (s.species[i] == kSmall) small += volume(s.radius[i]);
  }
  return small / all;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// q by orientation

TEST(Orientation, PerfectCoresOfEitherSpeciesReadOneForEveryShareAndRingCount) {
  for (const int K : {4, 6, 8})
    for (int step = 1; step <= 9; ++step)
      for (const int inner : {kSmall, kLarge}) {
        const double p0 = 0.1 * step;
        const SimulationState s = perfect_core(inner, p0, K);
        ASSERT_NEAR(small_share(s), p0, 0.02);  // the discrete rings hit the share to within 2 %
        const SegregationProfile prof = segregation_profile(s, kR, 0.005, one_slice(K));
        ASSERT_EQ(prof.two_species[0], 1);
        EXPECT_NEAR(prof.q[0], 1.0, 1e-12) << "K " << K << " p0 " << p0 << " inner " << inner;  // round-off only
      }
}

TEST(Orientation, SchemaOneNormalisationReadsAPerfectSmallCoreLow) {
  // The numbers: the larger of both references makes a perfect small core read 0.84 at
  // p0 = 0.3 with 6 rings; q (own orientation) reads 1.
  const SimulationState s = perfect_core(kSmall, 0.3, 6);
  const SegregationProfile prof = segregation_profile(s, kR, 0.005, one_slice(6));
  EXPECT_NEAR(prof.q[0], 1.0, 1e-12);
  EXPECT_NEAR(prof.q_v1[0], 0.84, 0.02);  // discrete rings: p0 = 0.3 to within 2 %
}

// ---------------------------------------------------------------------------------------------
// The noise floor

TEST(NoiseFloor, RandomMixOfAThousandSpheresReadsNoExcessBeyondThreeSpreads) {
  // 50 random slices of 1,000 spheres at equal bed volumes (771 small). Standardised excess
  // z = (q - q_floor) / q_floor_sd: pure counting noise has mean 0 and sd about 1; the wall
  // exclusion of the large centres (docs/observables.md) is real geometry that the relabellings
  // do not reproduce and shifts the mean up. Measured over these seeds: floor 0.066 +- 0.023,
  // mean z 0.18, largest z 2.37, largest q_excess 0.060 (q_excess > 0 only above the floor).
  int beyond = 0;
  double sum = 0.0;
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    const SimulationState s = random_slice(seed, 1000, 771);
    const SegregationProfile prof = segregation_profile(s, kR, 0.005, SegregationParams{}, seed, 0);
    ASSERT_GT(prof.q_floor_sd[0], 0.0);
    const double z = (prof.q[0] - prof.q_floor[0]) / prof.q_floor_sd[0];
    sum += z;
    beyond += z > 3.0;  // q_excess above 3 spreads / (1 - floor)
  }
  EXPECT_EQ(beyond, 0);
  // 0 for counting noise alone, up by the wall share; 3 standard errors of a 50-value mean: 0.42.
  EXPECT_GT(sum / 50, -0.42);
  EXPECT_LT(sum / 50, 0.42 + 0.3);
}

TEST(NoiseFloor, FloorOfAMixedSliceMatchesTheQOfIndependentRandomMixes) {
  // The floor is the q of random relabellings; independent random slices of the same counts, with
  // the same wall gap for both species (no wall-exclusion share), read the same on average.
  double q_sum = 0.0, floor_sum = 0.0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    Rng rng(seed);
    SimulationState s;
    for (int i = 0; i < 1000; ++i) {
      const int sp = i < 771 ? kSmall : kLarge;
      add(s, sp, sp == kSmall ? kRs : kRl, random_point(rng, kR - kRl, 0.0, 0.005));
    }
    const SegregationProfile prof = segregation_profile(s, kR, 0.005, SegregationParams{}, seed, 7);
    q_sum += prof.q[0];
    floor_sum += prof.q_floor[0];
  }
  // 40 q values of sd ~0.027 each: their mean scatters by 0.0043; the floors by far less.
  EXPECT_NEAR(q_sum / 40, floor_sum / 40, 0.013);
}

TEST(NoiseFloor, TenStraysInFifteenHundredGiveNoExcessAndNoFront) {
  // Ten large spheres scattered among 1,500 small: q reads about 0.28 (the issue), the floor as
  // much. A drum whose small half holds such slices, and whose large half is pure, has no wave.
  int beyond = 0, fronts = 0, fronts_v1 = 0;
  double q_sum = 0.0, excess_sum = 0.0, floor_sum = 0.0, sd_sum = 0.0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    SimulationState s;
    for (int k = 0; k < 7; ++k) {  // the seven slices of z < 0
      const SimulationState slice = random_slice(seed * 100 + k, 1510, 1500, -kL / 2 + 0.005 * k);
      for (std::size_t i = 0; i < slice.size(); ++i) add(s, slice.species[i], slice.radius[i], slice.position[i]);
    }
    Rng rng(seed);
    for (int i = 0; i < 3000; ++i) add(s, kLarge, kRl, random_point(rng, kR - kRl, 0.0, kL / 2));
    const SegregationProfile prof = segregation_profile(s, kR, kL, SegregationParams{}, seed, 0);
    for (int k = 0; k < 7; ++k) {
      ASSERT_EQ(prof.n_large[k], 10);
      EXPECT_GT(prof.q[k], 0.05);
      beyond += prof.q[k] > prof.q_floor[k] + 3.0 * prof.q_floor_sd[k];
      q_sum += prof.q[k];
      excess_sum += prof.q_excess[k];
      floor_sum += prof.q_floor[k];
      sd_sum += prof.q_floor_sd[k];
    }
    const SegregationWave wave = segregation_wave(prof, FrontParams{}, HalfDrum::small_half);
    fronts += std::isfinite(wave.edge);
    fronts_v1 += std::isfinite(wave_front_v1(prof, FrontParams{}));
  }
  // Measured over these seeds: mean q 0.31, mean floor 0.31 +- 0.11, mean q_excess 0.055 (the
  // clip at 0 keeps half of the noise), no slice beyond 3 spreads; v1 front on all 20 drums.
  EXPECT_GT(q_sum / 140, 0.2);    // the raw q reads the strays as segregation ...
  EXPECT_NEAR(floor_sum / 140, q_sum / 140, 0.03);  // ... and so does the floor: 140 slices of sd 0.11
  EXPECT_LT(excess_sum / 140, 0.1);  // the half-normal mean of sd 0.11 / (1 - 0.31) is 0.06
  EXPECT_LE(beyond, 2);          // of 140 slices; a normal tail would give 0.2
  EXPECT_EQ(fronts, 0);          // strays never fire the wave
  EXPECT_GE(fronts_v1, 15);      // the schema-1 threshold front fired on most of these drums
}

TEST(NoiseFloor, BitsDependOnSeedStepAndSliceOnlyNotOnParticleOrder) {
  const SimulationState s = random_slice(5, 1000, 771, -0.035, 0.07);
  const SegregationProfile a = segregation_profile(s, kR, kL, SegregationParams{}, 9, 1234);
  const SegregationProfile b = segregation_profile(permuted(s, 3), kR, kL, SegregationParams{}, 9, 1234);
  EXPECT_EQ(a.q, b.q);  // bitwise: every slice sum runs in id order
  EXPECT_EQ(a.q_floor, b.q_floor);
  EXPECT_EQ(a.q_floor_sd, b.q_floor_sd);
  const SegregationProfile other_step = segregation_profile(s, kR, kL, SegregationParams{}, 9, 1235);
  const SegregationProfile other_seed = segregation_profile(s, kR, kL, SegregationParams{}, 10, 1234);
  EXPECT_EQ(a.q, other_step.q);
  EXPECT_NE(a.q_floor, other_step.q_floor);
  EXPECT_NE(a.q_floor, other_seed.q_floor);
  EXPECT_NE(floor_seed(9, 1234, 3), floor_seed(9, 1234, 4));
}

TEST(NoiseFloor, ExcessIsTheShareOfTheRoomAboveTheFloor) {
  // q_excess = max(0, (q - floor) / (1 - floor)) exactly, and 0 where q is 0 by rule.
  const SimulationState s = random_slice(2, 400, 300);
  const SegregationProfile prof = segregation_profile(s, kR, 0.005, one_slice(6), 1, 1);
  EXPECT_EQ(prof.q_excess[0], std::max(0.0, (prof.q[0] - prof.q_floor[0]) / (1.0 - prof.q_floor[0])));
  SimulationState pure;
  for (int i = 0; i < 100; ++i) add(pure, kSmall, kRs, at(0.001 + 0.0003 * i, -1.0, 0.001));
  const SegregationProfile p = segregation_profile(pure, kR, 0.005, one_slice(6), 1, 1);
  EXPECT_EQ(p.q[0], 0.0);
  EXPECT_EQ(p.q_floor[0], 0.0);
  EXPECT_EQ(p.q_excess[0], 0.0);
}

// ---------------------------------------------------------------------------------------------
// The segregation wave

namespace {
// A paper drum of random beds, 1,000 particles per 5 mm slice: z > 0 large only; in
// [tongue_end, 0) a large core (r < 0.5 R) in small; z < tongue_end small with `strays` large
// per slice.
SimulationState tongue_drum(uint64_t seed, double tongue_end, int strays = 0) {
  Rng rng(seed);
  SimulationState s;
  for (int k = 0; k < 14; ++k) {
    const double z_lo = -kL / 2 + 0.005 * k;
    const double z_mid = z_lo + 0.0025;
    for (int i = 0; i < 1000; ++i) {
      Vec3 x = random_point(rng, kR - kRl, z_lo, 0.005);
      int sp = kSmall;
      if (z_mid > 0) sp = kLarge;
      else if (z_mid > tongue_end) sp = std::hypot(x.x(), x.y()) < 0.5 * kR ? kLarge : kSmall;
      else if (i < strays) sp = kLarge;
      add(s, sp, sp == kSmall ? kRs : kRl, x);
    }
  }
  return s;
}
}  // namespace

TEST(SegregationWave, ATongueOfLargeSpheresInTheCoreGivesItsTipWithinOneSlice) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const SimulationState s = tongue_drum(seed, -0.020);
    const SegregationProfile prof = segregation_profile(s, kR, kL, SegregationParams{}, seed, 0);
    const SegregationWave w = segregation_wave(prof, FrontParams{}, HalfDrum::small_half);
    ASSERT_TRUE(std::isfinite(w.edge)) << seed;
    EXPECT_NEAR(w.edge, -0.020, 0.005) << seed;  // within one slice
    EXPECT_EQ(w.slices, 4);
    EXPECT_GT(w.peak, 0.5);
    EXPECT_TRUE(w.peak_z < 0.0 && w.peak_z > -0.020);
    EXPECT_FALSE(w.at_cap);
    // No wave in the pure large half.
    EXPECT_TRUE(std::isnan(segregation_wave(prof, FrontParams{}, HalfDrum::large_half).edge));
  }
}

TEST(SegregationWave, FollowsTheCoreThroughAMixedBackgroundOfStrays) {
  // 30 large strays per slice beyond the tongue: the front stays at the tongue's tip.
  const SimulationState s = tongue_drum(7, -0.015, 30);
  const SegregationProfile prof = segregation_profile(s, kR, kL, SegregationParams{}, 7, 0);
  const SegregationWave w = segregation_wave(prof, FrontParams{}, HalfDrum::small_half);
  EXPECT_NEAR(w.edge, -0.015, 0.005);
  EXPECT_EQ(w.slices, 3);
}

TEST(SegregationWave, ATongueToTheEndCapArrivesThere) {
  const SimulationState s = tongue_drum(3, -0.040);
  const SegregationProfile prof = segregation_profile(s, kR, kL, SegregationParams{}, 3, 0);
  const SegregationWave w = segregation_wave(prof, FrontParams{}, HalfDrum::small_half);
  EXPECT_TRUE(w.at_cap);
  EXPECT_EQ(w.slices, 7);
  EXPECT_LT(w.edge, prof.hi[0]);  // in the end slice: what front_arrival_time looks for
  EXPECT_GE(w.edge, -kL / 2);
}

namespace {
// A hand-made profile of 6 slices of 0.1 over [-0.3, 0.3] (edges exact in binary), floor
// 0.1 +- 0.02 everywhere, both species everywhere.
SegregationProfile hand_profile(std::vector<double> q) {
  SegregationProfile p;
  for (int k = 0; k < 6; ++k) {
    p.lo.push_back(-0.3 + 0.1 * k);
    p.hi.push_back(-0.2 + 0.1 * k);
    p.z.push_back(-0.25 + 0.1 * k);
  }
  p.lo[3] = 0.0;  // exactly on the interface
  p.hi[2] = 0.0;
  p.q = std::move(q);
  for (double v : p.q) {
    p.q_floor.push_back(0.1);
    p.q_floor_sd.push_back(0.02);
    p.q_excess.push_back(std::max(0.0, (v - 0.1) / 0.9));
  }
  p.two_species.assign(6, 1);
  p.large_volume_fraction.assign(6, 0.2);
  return p;
}
}  // namespace

TEST(SegregationWave, RunStartsAtTheInterfaceAndStopsAtTheFirstQuietSlice) {
  // Slice 2 is the interface slice of z < 0, slice 3 that of z > 0. Significant: q > 0.1 +
  // 3 x 0.02 = 0.16 and q_excess >= 0.1 (q >= 0.19): slices 2 and 1, not 0; slice 3, not 4.
  const SegregationProfile p = hand_profile({0.15, 0.46, 0.91, 0.55, 0.1, 0.1});
  const SegregationWave w = segregation_wave(p, FrontParams{}, HalfDrum::small_half);
  EXPECT_EQ(w.slices, 2);
  EXPECT_EQ(w.peak_z, p.z[2]);
  EXPECT_NEAR(w.peak, 0.9, 1e-15);
  // The outermost slice (q_excess 0.4) is taken as filled to 0.4 / 0.9 of the peak's: its edge
  // at -0.1 - (4/9) 0.1.
  EXPECT_NEAR(w.edge, -0.1 - 0.1 * 4.0 / 9.0, 1e-15);
  const SegregationWave high = segregation_wave(p, FrontParams{}, HalfDrum::large_half);
  EXPECT_EQ(high.slices, 1);
  EXPECT_NEAR(high.edge, 0.1, 1e-15);  // a run of one slice fills it
}

TEST(SegregationWave, AQuietInterfaceSliceMeansNoWaveEvenWithSegregationFurtherOut) {
  const SegregationProfile p = hand_profile({0.9, 0.9, 0.12, 0.1, 0.1, 0.1});
  EXPECT_TRUE(std::isnan(segregation_wave(p, FrontParams{}, HalfDrum::small_half).edge));
  // With the margin and excess thresholds at 0, any q above its floor counts.
  FrontParams loose;
  loose.margin = 0.0;
  loose.min_excess = 0.0;
  EXPECT_EQ(segregation_wave(p, loose, HalfDrum::small_half).slices, 3);
}

TEST(SegregationWave, InvalidSettingsThrow) {
  const SegregationProfile p = hand_profile({0.9, 0.9, 0.9, 0.1, 0.1, 0.1});
  FrontParams bad;
  bad.margin = -1.0;
  EXPECT_THROW(segregation_wave(p, bad, HalfDrum::small_half), std::invalid_argument);
  bad = FrontParams{};
  bad.min_excess = 1.5;
  EXPECT_THROW(segregation_wave(p, bad, HalfDrum::small_half), std::invalid_argument);
  SegregationProfile short_floor = p;
  short_floor.q_floor.pop_back();
  EXPECT_THROW(segregation_wave(short_floor, FrontParams{}, HalfDrum::small_half), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// The contact mixing index

namespace {
// A simple cubic lattice of spheres (radius 1 mm, spacing 1.9 mm: six touching neighbours each)
// filling the lower half of the paper drum; species by `small_of(x)`.
template <typename F>
SimulationState lattice(F small_of) {
  SimulationState s;
  const double a = 0.0019;
  for (double z = -kL / 2 + a; z < kL / 2 - a; z += a)
    for (double y = -kR + a; y < -0.5 * a; y += a)
      for (double x = -kR + a; x < kR - a; x += a) {
        if (std::hypot(x, y) > kR - a) continue;
        const Vec3 p(x, y, z);
        add(s, small_of(p) ? kSmall : kLarge, 0.001, p);
      }
  return s;
}
}  // namespace

TEST(MixingIndex, FullySeparatedHalvesReadNearOneAndShuffledLabelsNearZero) {
  SimulationState halves = lattice([](const Vec3& x) { return x.z() < 0; });
  const SegregationParams p;
  const ContactStats separated = contact_stats(halves, contact_list(halves, kR, kL), kR, kL, p);
  ASSERT_GT(separated.pair_contacts, 40000);
  // Only the contacts across z = 0 are unlike: about 1 / 36 of the expected number.
  EXPECT_GT(separated.mixing_index_drum, 0.95);
  Rng rng(4);
  SimulationState shuffled = halves;
  for (std::size_t i = shuffled.size() - 1; i > 0; --i) std::swap(shuffled.species[i], shuffled.species[rng.next() % (i + 1)]);
  const ContactStats mixed = contact_stats(shuffled, contact_list(shuffled, kR, kL), kR, kL, p);
  EXPECT_EQ(mixed.pair_contacts, separated.pair_contacts);  // the same contacts, relabelled
  // The unlike count of ~45,000 contacts at p = 1/2 scatters by ~110, 0.5 % of its expectation.
  EXPECT_NEAR(mixed.mixing_index_drum, 0.0, 0.02);
  EXPECT_NEAR(mixed.mixing_index_slices, 0.0, 0.02);
  for (double m : mixed.mixing_index) EXPECT_NEAR(m, 0.0, 0.1);  // ~3,000 contacts per slice
}

TEST(MixingIndex, ARadialCoreReadsHighInItsSlicesWhereverTheCoreSits) {
  // Large spheres in a core of radius 15 mm about the axis, or about a point 12 mm below it (a
  // core that sank): the index does not care where the core sits.
  for (const double depth : {0.0, 0.012}) {
    SimulationState s = lattice([&](const Vec3& x) { return std::hypot(x.x(), x.y() + depth) > 0.015; });
    const ContactStats c = contact_stats(s, contact_list(s, kR, kL), kR, kL, SegregationParams{});
    EXPECT_GT(c.mixing_index_slices, 0.8) << depth;
    for (double m : c.mixing_index) EXPECT_GT(m, 0.75) << depth;
  }
}

TEST(MixingIndex, CountsAreIntegersSoTheResultDoesNotDependOnParticleOrder) {
  const SimulationState s = lattice([](const Vec3& x) { return x.x() + 0.3 * x.z() < 0.004; });
  const SimulationState p = permuted(s, 8);
  const ContactStats a = contact_stats(s, contact_list(s, kR, kL), kR, kL, SegregationParams{});
  const ContactStats b = contact_stats(p, contact_list(p, kR, kL), kR, kL, SegregationParams{});
  EXPECT_EQ(a.mixing_index_drum, b.mixing_index_drum);  // bitwise
  EXPECT_EQ(a.mixing_index_slices, b.mixing_index_slices);
  EXPECT_EQ(std::vector<double>(a.mixing_index), b.mixing_index);
  EXPECT_EQ(a.pair_contacts, b.pair_contacts);
}

TEST(MixingIndex, WallContactsAndOverlapComeFromTheGeometry) {
  SimulationState s;
  add(s, kSmall, 0.001, Vec3(0.0, -(kR - 0.0009), 0.0));  // 0.1 mm into the mantle
  add(s, kSmall, 0.001, Vec3(0.0, -0.01, -kL / 2 + 0.0008));  // 0.2 mm into the low cap
  add(s, kLarge, 0.0015, Vec3(0.0, -0.01, -kL / 2 + 0.0008 + 0.0024));  // 0.1 mm into the small one
  const ContactStats c = contact_stats(s, contact_list(s, kR, kL), kR, kL, SegregationParams{});
  EXPECT_EQ(c.wall_contacts, 2);
  EXPECT_EQ(c.pair_contacts, 1);
  EXPECT_NEAR(c.max_overlap, 0.0002 / 0.002, 1e-12);  // the cap overlap per small diameter
  EXPECT_TRUE(std::isnan(c.mixing_index_drum) || c.mixing_index_drum <= 1.0);
}

// ---------------------------------------------------------------------------------------------
// c_large: the large share of each slice's particle volume

TEST(LargeShare, IsTheLargeShareOfTheSlicesParticleVolume) {
  const SimulationState s = random_slice(4, 500, 400);
  const SegregationProfile prof = segregation_profile(s, kR, 0.005, one_slice(6));
  EXPECT_NEAR(prof.large_volume_fraction[0], 100 * volume(kRl) / (100 * volume(kRl) + 400 * volume(kRs)), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Free surface, bed height, flowing layer, interface width

namespace {
// Depth of x below the plane y = slope x + offset, along its normal.
double depth_below(const Vec3& x, double slope, double offset) {
  return (slope * x.x() + offset - x.y()) / std::sqrt(1.0 + slope * slope);
}

// Velocities of a synthetic flowing layer on that bed: along the surface, downslope (towards -x
// for a positive slope), u(depth) = u0 above `plug` and k (delta - depth) below, one line
// through zero at depth delta (the rigidly rotating bed moves upslope below it).
void set_layer_velocity(SimulationState& s, double slope, double offset, double u0, double plug, double delta) {
  const double k = u0 / (delta - plug);
  const double c = 1.0 / std::sqrt(1.0 + slope * slope);
  const Vec3 down(-c, -slope * c, 0.0);  // unit vector down the surface
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double d = depth_below(s.position[i], slope, offset);
    s.velocity[i] = (d < plug ? u0 : k * (delta - d)) * down;
  }
}
}  // namespace

TEST(FreeSurface, BedHeightIsTheSurfaceHeightAtTheAxis) {
  // The surface line runs through the highest points of the bed, a random ~0.3 mm below the
  // plane (docs/observables.md): within 1 mm (half a small diameter) of the plane's height at
  // x = 0, at 0 and 30 degrees, above and below the axis.
  for (const double angle : {0.0, 30.0})
    for (const double offset : {-0.004, 0.0, 0.006}) {
      const FreeSurface f = free_surface(tilted_bed(angle, offset, 3), kR, kL);
      EXPECT_NEAR(f.intercept, offset, 0.001) << angle << " " << offset;
      EXPECT_NEAR(std::atan(f.slope) * 180.0 / kPi, angle, 1.0);
    }
}

TEST(FreeSurface, BedHeightMovesWithTheBed) {
  // Lifting every particle by 2 mm lifts the bed height by 2 mm (round-off of the sums only).
  SimulationState s = tilted_bed(25.0, -0.003, 5);
  const double before = free_surface(s, kR, kL).intercept;
  for (Vec3& x : s.position) x.y() += 0.002;
  EXPECT_NEAR(free_surface(s, kR, kL).intercept, before + 0.002, 1e-12);
}

TEST(FlowingLayer, ThicknessIsTheDepthWhereTheDownslopeVelocityChangesSign) {
  // Linear below the plug, so each depth bin's mean velocity lies on the line at its particles'
  // mean depth, and the interpolated crossing is the line's zero to round-off, whatever the
  // surface's small offset from the plane.
  for (const double angle : {20.0, 32.0})
    for (const double delta : {0.006, 0.011}) {
      SimulationState s = tilted_bed(angle, 0.0, 9);
      const double slope = std::tan(angle * kPi / 180.0);
      const FreeSurface f = free_surface(s, kR, kL);
      // Velocities relative to the fitted surface, so that the depths agree with the method's.
      set_layer_velocity(s, f.slope, f.intercept, 0.25, 0.0035, delta);
      const FlowingLayer layer = flowing_layer(s, kR, kL, f);
      EXPECT_NEAR(layer.thickness, delta, 1e-9) << angle << " " << delta;
      EXPECT_DOUBLE_EQ(layer.surface_speed, 0.25);  // the top 3 mm all move at u0 (a power of 2)
      (void)slope;
    }
}

TEST(FlowingLayer, RigidRotationHasNoLayerAndARestingBedNone) {
  // Solid-body rotation at 1.5 rad/s about the axis: the surface moves upslope on one side and
  // down on the other; at the column through the axis the top layer moves upslope: no layer.
  SimulationState s = tilted_bed(30.0, 0.0, 2);
  const FreeSurface f = free_surface(s, kR, kL);
  for (std::size_t i = 0; i < s.size(); ++i) s.velocity[i] = 1.5 * Vec3(-s.position[i].y(), s.position[i].x(), 0.0);
  const FlowingLayer rigid = flowing_layer(s, kR, kL, f);
  EXPECT_TRUE(std::isnan(rigid.thickness));
  EXPECT_TRUE(std::isnan(rigid.surface_speed));
  Rng rng(1);
  for (Vec3& v : s.velocity) v = 1e-5 * Vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
  EXPECT_TRUE(std::isnan(flowing_layer(s, kR, kL, f).thickness));  // noise is not a flow
  s.velocity.clear();
  EXPECT_TRUE(std::isnan(flowing_layer(s, kR, kL, f).surface_speed));  // no velocities at all
}

namespace {
// A bed below y = 0 whose large-volume share along z ramps linearly from 0 at z = -w/2 to 1 at
// z = +w/2 (small only below, large only above): the share is set through the probability of
// drawing a large sphere at the sphere's centre.
SimulationState ramp_bed(double w, uint64_t seed) {
  Rng rng(seed);
  SimulationState s;
  const double vs = volume(kRs), vl = volume(kRl);
  while (s.size() < 40000) {
    const Vec3 x(kR * (2 * rng.uniform() - 1), -kR * rng.uniform(), 0.5 * kL * (2 * rng.uniform() - 1));
    const double c = std::clamp(x.z() / w + 0.5, 0.0, 1.0);  // target large volume share
    // Number share p of large spheres giving the volume share c at equal number density.
    const double p = c * vs / (c * vs + (1.0 - c) * vl);
    const int species = rng.uniform() < p ? kLarge : kSmall;
    const double r = species == kSmall ? kRs : kRl;
    if (std::hypot(x.x(), x.y()) > kR - r || std::abs(x.z()) > 0.5 * kL - r || x.y() + r > 0) continue;
    add(s, species, r, x);
  }
  return s;
}
}  // namespace

TEST(InterfaceWidth, ASharpInterfaceReadsLessThanOneBin) {
  // Small spheres wholly in z < 0, large wholly in z > 0 (the settled bed behind the divider):
  // the volume share jumps at z = 0, a bin edge; the 0.1 and 0.9 crossings are interpolated
  // between the neighbouring bin centres: 0.8 bins = 0.4 mm.
  SimulationState s;
  Rng rng(6);
  while (s.size() < 20000) {
    const bool small = s.size() % 2 == 0;
    const double r = small ? kRs : kRl;
    Vec3 x = random_point(rng, kR - r, small ? -kL / 2 + r : r, kL / 2 - 2 * r);
    add(s, small ? kSmall : kLarge, r, x);
  }
  EXPECT_NEAR(interface_width(s, kL), 0.8 * kRs / 2, 1e-12);  // bins of a quarter small diameter
}

TEST(InterfaceWidth, ALinearRampReadsEightTenthsOfItsWidth) {
  // The share rises linearly over w: from 0.1 to 0.9 over 0.8 w; the random bed scatters the
  // crossings by about a bin.
  for (const double w : {0.010, 0.030}) EXPECT_NEAR(interface_width(ramp_bed(w, 4), kL), 0.8 * w, 0.0015) << w;
}

TEST(InterfaceWidth, NaNWithOneSpecies) {
  SimulationState s;
  for (int i = 0; i < 100; ++i) add(s, kSmall, kRs, Vec3(0.0, -0.01, -0.03 + 0.0006 * i));
  EXPECT_TRUE(std::isnan(interface_width(s, kL)));
}
