// Unit tests of engine/observables: q(z), wave front, penetration depth, angle of repose, on
// hand-built states. Definitions: docs/observables.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "drum_state_helpers.h"
#include "observables.h"
#include "rng.h"

using namespace segwave;
using namespace segwave::drum_test;

namespace {


// Centre radius of ring k of `rings` in a drum of radius R.
double ring_centre(int k, int rings, double R) { return (k + 0.5) * R / rings; }

// One slice covering the whole (short) drum: drum length = slice width.
SegregationParams one_slice(int rings) {
  SegregationParams p;
  p.slice_width = 0.01;
  p.rings = rings;
  return p;
}

// n particles of one species spread over the lower half of ring k (one slice of length 0.01).
void fill_ring(SimulationState& s, int species, int n, int k, int rings) {
  const double r = species == kSmall ? kRs : kRl;
  for (int j = 0; j < n; ++j)
    add(s, species, r, at(ring_centre(k, rings, kR), -kPi * (j + 0.5) / n, -0.004 + 0.008 * (j + 0.5) / n));
}

// Lower half-disc bed (a half-filled resting drum) of one slice [z_lo, z_lo + width], n particles
// at uniform random positions, exactly n_small of them small, species order shuffled. Centres
// stay one own radius inside the mantle (as in a real drum: large centres are kept further out),
// or, with `equal_wall_gap`, one large radius for both species (pure counting noise).
SimulationState random_half_disc_slice(uint64_t seed, int n, int n_small, double z_lo, double width,
                                       bool equal_wall_gap = false) {
  Rng rng(seed);
  std::vector<uint8_t> species(n, kLarge);
  std::fill(species.begin(), species.begin() + n_small, kSmall);
  for (int i = n - 1; i > 0; --i) std::swap(species[i], species[rng.next() % (i + 1)]);  // Fisher-Yates
  SimulationState s;
  for (int i = 0; i < n; ++i) {
    const double r = species[i] == kSmall ? kRs : kRl;
    const double reach = kR - (equal_wall_gap ? kRl : r);
    const double r_perp = reach * std::sqrt(rng.uniform());  // uniform in area
    const double phi = -kPi * rng.uniform();                 // lower half
    add(s, species[i], r, at(r_perp, phi, z_lo + width * rng.uniform()));
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Segregation profile q(z)

TEST(Segregation, ProportionalSmallVolumeInEveryRingReadsZero) {
  // Ring k holds (k+1) * (4 small, 2 large): V_s,k / V_k is the same in every ring.
  SimulationState s;
  for (int k = 0; k < 6; ++k) {
    fill_ring(s, kSmall, 4 * (k + 1), k, 6);
    fill_ring(s, kLarge, 2 * (k + 1), k, 6);
  }
  const SegregationProfile prof = segregation_profile(s, kR, 0.01, one_slice(6));
  ASSERT_EQ(prof.z.size(), 1u);
  EXPECT_EQ(prof.two_species[0], 1);
  EXPECT_LT(prof.q[0], 1e-12);  // exact 0 up to the round-off of a few sums of ~100 terms
}

TEST(Segregation, ShuffledMixtureReadsOnlyTheCountingNoiseFloor) {
  // Paper-like slice: 5 mm of a half-filled 35 mm drum, 1000 particles at equal bed volumes of
  // 2 mm and 3 mm spheres (771 small, 229 large), species shuffled. Measured over these 20
  // seeds: mean q = 0.070, range 0.027..0.124; over 200 seeds: mean 0.072, sd 0.027, max 0.157
  // (docs/observables.md).
  double sum = 0.0, max_q = 0.0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const SimulationState s = random_half_disc_slice(seed, 1000, 771, 0.0, 0.005);
    const double q = segregation_profile(s, kR, 0.005, SegregationParams{}).q[0];
    sum += q;
    max_q = std::max(max_q, q);
  }
  const double mean = sum / 20;
  EXPECT_GT(mean, 0.04);  // the 20-seed mean has a standard error of 0.006: +-5 sigma band
  EXPECT_LT(mean, 0.10);
  EXPECT_LT(max_q, 0.2);  // no single mixed slice above ~3x the floor (200-seed max 0.157)
}

TEST(Segregation, CountingNoiseFallsAsOneOverSquareRootOfParticleCount) {
  // With the same wall gap for both species the floor is pure counting noise: 4x the particles
  // gives half the q. Measured 20-seed means: 0.0706 and 0.0324, ratio 0.46.
  double q_1000 = 0.0, q_4000 = 0.0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    q_1000 += segregation_profile(random_half_disc_slice(seed, 1000, 771, 0.0, 0.005, true), kR, 0.005, {}).q[0];
    q_4000 += segregation_profile(random_half_disc_slice(seed, 4000, 3084, 0.0, 0.005, true), kR, 0.005, {}).q[0];
  }
  EXPECT_NEAR(q_4000 / q_1000, 0.5, 0.1);  // each 20-seed mean scatters by ~8 %: ratio by ~0.05
}

TEST(Segregation, WallExclusionOfLargeCentresLeavesASmallGeometricFloor) {
  // With each species kept one own radius from the mantle, the outer ring is slightly richer
  // in small particles: at 16000 particles per slice the counting noise (0.015 with equal gaps)
  // is below this geometric share. Measured 20-seed means: 0.029 vs 0.017.
  double own_gap = 0.0, equal_gap = 0.0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    own_gap += segregation_profile(random_half_disc_slice(seed, 16000, 12336, 0.0, 0.005), kR, 0.005, {}).q[0];
    equal_gap += segregation_profile(random_half_disc_slice(seed, 16000, 12336, 0.0, 0.005, true), kR, 0.005, {}).q[0];
  }
  EXPECT_GT(own_gap / equal_gap, 1.3);  // measured 1.7; 20-seed means scatter by ~8 % each
}

TEST(Segregation, SmallCoreInInnerRingsReadsOne) {
  SimulationState s;
  for (int k = 0; k < 3; ++k) fill_ring(s, kSmall, 30 * (2 * k + 1), k, 6);
  for (int k = 3; k < 6; ++k) fill_ring(s, kLarge, 10 * (2 * k + 1), k, 6);
  const SegregationProfile prof = segregation_profile(s, kR, 0.01, one_slice(6));
  EXPECT_NEAR(prof.q[0], 1.0, 1e-12);  // Q equals its reference up to round-off
}

TEST(Segregation, LargeCoreInInnerRingsReadsOne) {
  // The region-B tongue: large particles in the core, small outside.
  SimulationState s;
  for (int k = 0; k < 2; ++k) fill_ring(s, kLarge, 10 * (2 * k + 1), k, 6);
  for (int k = 2; k < 6; ++k) fill_ring(s, kSmall, 30 * (2 * k + 1), k, 6);
  const SegregationProfile prof = segregation_profile(s, kR, 0.01, one_slice(6));
  EXPECT_NEAR(prof.q[0], 1.0, 1e-12);  // round-off only
}

TEST(Segregation, ImperfectLargeCoreIsNormalisedByTheLargeCoreArrangement) {
  // Two rings. Ring 0: 20 large + 2 small; ring 1: 2 large + 150 small. Here Q exceeds the
  // small-core reference (which alone would clamp q to 1); against the large-core reference
  // Q / Q_seg = 1 - V_s,0 / (p0 V_0) exactly.
  SimulationState s;
  fill_ring(s, kLarge, 20, 0, 2);
  fill_ring(s, kSmall, 2, 0, 2);
  fill_ring(s, kLarge, 2, 1, 2);
  fill_ring(s, kSmall, 150, 1, 2);
  SegregationParams p = one_slice(2);
  p.min_species_count = 1;
  const double vs = 4.0 / 3.0 * kPi * kRs * kRs * kRs, vl = 4.0 / 3.0 * kPi * kRl * kRl * kRl;
  const double v0 = 20 * vl + 2 * vs, total = 22 * vl + 152 * vs, p0 = 152 * vs / total;
  const double expected = 1.0 - 2 * vs / (p0 * v0);  // = 0.95717
  EXPECT_NEAR(segregation_profile(s, kR, 0.01, p).q[0], expected, 1e-12);  // round-off only
}

TEST(Segregation, ShellAroundAThinCoreIsClampedToOne) {
  // Large in ring 0 and 2, small in ring 1 only: Q is the largest deviation any arrangement can
  // reach, above both contiguous references; q is clamped to 1 (documented).
  SimulationState s;
  fill_ring(s, kLarge, 10, 0, 3);
  fill_ring(s, kSmall, 100, 1, 3);
  fill_ring(s, kLarge, 60, 2, 3);
  EXPECT_EQ(segregation_profile(s, kR, 0.01, one_slice(3)).q[0], 1.0);  // exact: the clamp
}

TEST(Segregation, SingleSpeciesSliceReadsZero) {
  SimulationState s;
  for (int k = 0; k < 6; ++k) fill_ring(s, kSmall, 20 + 10 * k, k, 6);
  const SegregationProfile prof = segregation_profile(s, kR, 0.01, one_slice(6));
  EXPECT_EQ(prof.two_species[0], 0);
  EXPECT_EQ(prof.q[0], 0.0);  // exact by definition
  EXPECT_EQ(prof.n_small[0], 6 * 20 + 10 * 15);
  EXPECT_EQ(prof.n_large[0], 0);
}

TEST(Segregation, FewerThanMinimumOfOneSpeciesReadsZero) {
  // A perfect large core of 9 particles in a small slice: below min_species_count = 10, q = 0;
  // the same with 10 large particles reads 1.
  const auto build = [](int n_large) {
    SimulationState s;
    fill_ring(s, kLarge, n_large, 0, 6);
    for (int k = 1; k < 6; ++k) fill_ring(s, kSmall, 40, k, 6);
    return s;
  };
  const SegregationProfile nine = segregation_profile(build(9), kR, 0.01, one_slice(6));
  EXPECT_EQ(nine.two_species[0], 0);
  EXPECT_EQ(nine.q[0], 0.0);  // exact by definition
  const SegregationProfile ten = segregation_profile(build(10), kR, 0.01, one_slice(6));
  EXPECT_EQ(ten.two_species[0], 1);
  EXPECT_NEAR(ten.q[0], 1.0, 1e-12);  // round-off only
}

TEST(Segregation, QStaysInTheUnitIntervalAndNeverBelowSchemaOneForRandomConfigurations) {
  // Random ring counts, per-ring species probabilities and ring numbers: structured and
  // unstructured slices alike.
  Rng rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const int rings = 1 + static_cast<int>(rng.next() % 8);
    SimulationState s;
    for (int k = 0; k < rings; ++k) {
      const double p_small = rng.uniform();
      const int n = static_cast<int>(rng.next() % 60);
      for (int j = 0; j < n; ++j) {
        const int sp = rng.uniform() < p_small ? kSmall : kLarge;
        const double r_perp = kR / rings * (k + rng.uniform());
        add(s, sp, sp == kSmall ? kRs : kRl, at(r_perp, -kPi * rng.uniform(), 0.01 * (rng.uniform() - 0.5)));
      }
    }
    SegregationParams p = one_slice(rings);
    p.min_species_count = 1;
    const SegregationProfile prof = segregation_profile(s, kR, 0.01, p);
    const double q = prof.q[0];
    ASSERT_TRUE(q >= 0.0 && q <= 1.0) << "trial " << trial << " q = " << q;  // exact bounds
    // Normalised by one of the two references (its own orientation) instead of their maximum
    // (schema 1): never lower. The floor and the excess are in [0, 1] too.
    ASSERT_GE(q, prof.q_v1[0]) << trial;  // exact: the same Q over a smaller or equal reference
    ASSERT_TRUE(prof.q_floor[0] >= 0.0 && prof.q_floor[0] <= 1.0) << trial;
    ASSERT_TRUE(prof.q_excess[0] >= 0.0 && prof.q_excess[0] <= 1.0) << trial;
  }
}

TEST(Segregation, SlicesCoverTheDrumWithANarrowerLastSlice) {
  // Length 1, width 0.375: [-0.5, -0.125], [-0.125, 0.25], [0.25, 0.5]. All values exact in binary.
  const SegregationProfile prof = segregation_profile(SimulationState{}, 1.0, 1.0, {0.375, 6, 10});
  ASSERT_EQ(prof.z.size(), 3u);
  EXPECT_EQ(prof.z[0], -0.3125);
  EXPECT_EQ(prof.z[1], 0.0625);
  EXPECT_EQ(prof.z[2], 0.375);
  EXPECT_EQ(prof.q_mean, 0.0);  // empty drum
}

TEST(Segregation, WidthThatDividesTheLengthGivesNoSliverSlice) {
  // 0.070 / 0.005 is 14.000000000000002 in floating point: still 14 slices of 5 mm.
  const SegregationProfile prof = segregation_profile(SimulationState{}, kR, kL, SegregationParams{});
  ASSERT_EQ(prof.z.size(), 14u);
  EXPECT_NEAR(prof.z.front(), -0.0325, 1e-15);  // round-off of -L/2 + w/2
  EXPECT_NEAR(prof.z.back(), 0.0325, 1e-15);
}

TEST(Segregation, ParticlesAreAssignedByTheSliceOfTheirCentre) {
  // Slices of 0.25 over [-0.5, 0.5]. A centre on a boundary belongs to the upper slice; centres
  // beyond the caps (overlapping a cap) fall into the end slices.
  SimulationState s;
  const std::vector<double> zs = {-0.7, -0.5, -0.2500001, -0.25, 0.0, 0.2499, 0.5, 0.6};
  for (double z : zs) add(s, kSmall, 0.01, Vec3(0.1, -0.1, z));
  const SegregationProfile prof = segregation_profile(s, 1.0, 1.0, {0.25, 6, 10});
  ASSERT_EQ(prof.z.size(), 4u);
  EXPECT_EQ(prof.n_small, (std::vector<int32_t>{3, 1, 2, 2}));
}

TEST(Segregation, RingBoundaryAndOutsideRadiusGoToTheOuterRing) {
  // Two rings of a unit drum, ring 0 is r < 0.5; equal particle volumes. Ring 0: 10 small +
  // 10 large at r = 0.25; ring 1: 10 small at r = 0.5 (the boundary) and 10 large each at
  // r = 1.0 and 1.2 (beyond the mantle). p0 = 0.4, Q = 2 + 2, Q_seg (small core) = 12 + 12:
  // q = 1/6. Boundary particles counted in ring 0 would make ring 1 pure and read 1.
  SimulationState s;
  for (int j = 0; j < 10; ++j) {
    add(s, kSmall, 0.01, at(0.25, -0.3 * j, 0.0));
    add(s, kLarge, 0.01, at(0.25, -0.3 * j - 0.1, 0.0));
    add(s, kSmall, 0.01, Vec3(j % 2 ? 0.5 : 0.0, j % 2 ? 0.0 : -0.5, 0.0));  // exactly r = 0.5
    add(s, kLarge, 0.01, at(1.0, -0.3 * j, 0.0));
    add(s, kLarge, 0.01, at(1.2, -0.3 * j, 0.0));
  }
  const SegregationProfile prof = segregation_profile(s, 1.0, 1.0, {1.0, 2, 10});
  EXPECT_NEAR(prof.q[0], 1.0 / 6.0, 1e-12);  // round-off only
}

TEST(Segregation, AllVolumeInOneRingReadsZero) {
  // One ring (or every particle in the same ring): no radial structure can be resolved; Q and
  // Q_seg are both round-off and their ratio meaningless, so q = 0. Many random radii, so that
  // some configurations leave a non-zero round-off Q.
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    SimulationState s;
    Rng rng(seed);
    for (int j = 0; j < 200; ++j) {
      const int sp = rng.uniform() < 0.3 ? kLarge : kSmall;
      add(s, sp, (sp == kSmall ? kRs : kRl) * (0.9 + 0.2 * rng.uniform()), at(0.02 * rng.uniform(), -3.0 * rng.uniform(), 0.0));
    }
    ASSERT_EQ(segregation_profile(s, kR, 0.01, one_slice(1)).q[0], 0.0) << seed;  // exact by definition
    ASSERT_EQ(segregation_profile(s, 0.5, 0.01, one_slice(6)).q[0], 0.0) << seed;  // all in ring 0 of a wide drum
  }
}

TEST(Segregation, LargeVolumeFractionIsTheLargeShareOfParticleVolume) {
  // Slices of 0.25 over [-0.5, 0.5]: one small and one large in slice 0, nothing in slice 1,
  // two large in slice 2, three small in slice 3.
  SimulationState s;
  add(s, kSmall, 0.01, Vec3(0, -0.1, -0.4));
  add(s, kLarge, 0.015, Vec3(0, -0.2, -0.4));
  add(s, kLarge, 0.015, Vec3(0, -0.2, 0.1));
  add(s, kLarge, 0.015, Vec3(0, -0.3, 0.1));
  for (int j = 0; j < 3; ++j) add(s, kSmall, 0.01, Vec3(0, -0.1 * j, 0.4));
  const SegregationProfile prof = segregation_profile(s, 1.0, 1.0, {0.25, 6, 10});
  EXPECT_NEAR(prof.large_volume_fraction[0], 3.375 / 4.375, 1e-15);  // (1.5)^3 : 1, round-off
  EXPECT_EQ(prof.large_volume_fraction[1], 0.0);                     // empty slice
  EXPECT_EQ(prof.large_volume_fraction[2], 1.0);                     // exact
  EXPECT_EQ(prof.large_volume_fraction[3], 0.0);                     // exact
  EXPECT_EQ(prof.n_large, (std::vector<int32_t>{1, 0, 2, 0}));
  EXPECT_EQ(prof.n_small, (std::vector<int32_t>{1, 0, 0, 3}));
}

TEST(Segregation, QMeanIsThePlainMeanOverAllSlices) {
  // Three slices of 0.01: a perfect small core (q = 1), one species only (q = 0), empty (q = 0).
  SimulationState s;
  for (int k = 0; k < 3; ++k) fill_ring(s, kSmall, 30 * (2 * k + 1), k, 6);
  for (int k = 3; k < 6; ++k) fill_ring(s, kLarge, 10 * (2 * k + 1), k, 6);  // slice 0: z in [-0.004, 0.004]
  for (int j = 0; j < 20; ++j) add(s, kSmall, kRs, at(0.01, -0.1 * j, 0.01));  // slice 1
  for (Vec3& x : s.position) x.z() -= 0.01;  // shift: slices [-0.015, -0.005], [-0.005, 0.005], [0.005, 0.015]
  const SegregationProfile prof = segregation_profile(s, kR, 0.03, one_slice(6));
  ASSERT_EQ(prof.z.size(), 3u);
  EXPECT_NEAR(prof.q[0], 1.0, 1e-12);       // round-off only
  EXPECT_EQ(prof.q[1], 0.0);
  EXPECT_NEAR(prof.q_mean, 1.0 / 3.0, 1e-12);  // round-off only
}

TEST(Segregation, ResultDependsOnlyOnParticleContentNotOnCallCount) {
  const SimulationState s = random_half_disc_slice(3, 1000, 771, -0.035, 0.07);
  const SegregationProfile a = segregation_profile(s, kR, kL, {});
  const SegregationProfile b = segregation_profile(s, kR, kL, {});
  EXPECT_EQ(a.q, b.q);  // bitwise: no hidden state
  EXPECT_EQ(a.q_mean, b.q_mean);
}

TEST(Segregation, InvalidInputsThrow) {
  SimulationState s;
  add(s, kSmall, kRs, Vec3::Zero());
  EXPECT_THROW(segregation_profile(s, kR, kL, {0.0, 6, 10}), std::invalid_argument);
  EXPECT_THROW(segregation_profile(s, kR, kL, {0.005, 0, 10}), std::invalid_argument);
  EXPECT_THROW(segregation_profile(s, kR, kL, {0.005, 6, -1}), std::invalid_argument);
  EXPECT_THROW(segregation_profile(s, -kR, kL, {}), std::invalid_argument);
  EXPECT_THROW(segregation_profile(s, kR, 0.0, {}), std::invalid_argument);
  SimulationState bad_species = s;
  bad_species.species[0] = 2;
  EXPECT_THROW(segregation_profile(bad_species, kR, kL, {}), std::invalid_argument);
  SimulationState short_radius = s;
  short_radius.radius.clear();
  EXPECT_THROW(segregation_profile(short_radius, kR, kL, {}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Schema 1's wave front (front_v1) and the penetration depth on hand-made profiles

namespace {
SegregationProfile profile(std::vector<double> q, std::vector<uint8_t> two, std::vector<double> lvf = {}) {
  SegregationProfile p;
  p.z = {-0.4, -0.3, -0.2, -0.1, 0.1, 0.2};
  p.q = std::move(q);
  p.two_species = std::move(two);
  p.large_volume_fraction = lvf.empty() ? std::vector<double>(p.z.size(), 0.0) : std::move(lvf);
  p.n_small.assign(p.z.size(), 0);
  p.n_large.assign(p.z.size(), 0);
  return p;
}
const std::vector<uint8_t> kAllTwo = {1, 1, 1, 1, 1, 1};
}  // namespace

TEST(WaveFrontV1, InterpolatesLinearlyBetweenSliceCentres) {
  // Crossing of 0.1 between q = 0.05 at z = -0.3 and q = 0.3 at z = -0.2: t = 0.2, z = -0.28.
  const auto prof = profile({0.0, 0.05, 0.3, 0.6, 0.9, 0.9}, kAllTwo);
  EXPECT_NEAR(wave_front_v1(prof, FrontParams{}), -0.28, 1e-15);  // round-off of one interpolation
}

TEST(WaveFrontV1, UsesTheRequestedThreshold) {
  // Threshold 0.4: crossing between 0.3 at -0.2 and 0.6 at -0.1, t = 1/3.
  const auto prof = profile({0.0, 0.05, 0.3, 0.6, 0.9, 0.9}, kAllTwo);
  EXPECT_NEAR(wave_front_v1(prof, {0.4, 0.05}), -0.2 + 0.1 / 3.0, 1e-15);  // round-off
}

TEST(WaveFrontV1, TakesTheMostNegativeSliceAboveThresholdEvenBeyondAGap) {
  // q = 0.2 at -0.3 is detached from the main wave: the front is its crossing, t = 0.5.
  const auto prof = profile({0.0, 0.2, 0.0, 0.6, 0.9, 0.9}, kAllTwo);
  EXPECT_NEAR(wave_front_v1(prof, FrontParams{}), -0.35, 1e-15);  // round-off
}

TEST(WaveFrontV1, SingleSpeciesSliceNeverQualifiesAndCountsAsZero) {
  // The outermost slice reads 0.9 but holds one species only: it is skipped, and as the outer
  // neighbour of the 0.5 slice it interpolates as q = 0: t = 0.2, z = -0.38.
  const auto prof = profile({0.9, 0.5, 0.6, 0.6, 0.9, 0.9}, {0, 1, 1, 1, 1, 1});
  EXPECT_NEAR(wave_front_v1(prof, FrontParams{}), -0.38, 1e-15);  // round-off
}

TEST(WaveFrontV1, OutermostSliceAboveThresholdGivesItsCentre) {
  const auto prof = profile({0.5, 0.5, 0.6, 0.6, 0.9, 0.9}, kAllTwo);
  EXPECT_EQ(wave_front_v1(prof, FrontParams{}), -0.4);  // exact: no interpolation
}

TEST(WaveFrontV1, NaNWhenNoSliceInTheSmallHalfExceedsTheThreshold) {
  // 0.1 exactly does not exceed 0.1; slices at z > 0 never count.
  const auto prof = profile({0.0, 0.1, 0.05, 0.1, 0.9, 0.9}, kAllTwo);
  EXPECT_TRUE(std::isnan(wave_front_v1(prof, FrontParams{})));
}

TEST(WaveFrontV1, FollowsTheFrontOfAComputedProfile) {
  // Segregated slices at z in [-0.02, 0]: a large core + small outside; mixed single-species
  // small slices further out. Front: the outer neighbour of the slice centred at -0.0175 is
  // single species (q = 0), interpolation t = 0.1 / 1: z = -0.0225 + 0.1 * 0.005.
  SimulationState s;
  for (double zc : {-0.0175, -0.0125, -0.0075, -0.0025}) {
    for (int j = 0; j < 20; ++j) add(s, kLarge, kRl, at(ring_centre(0, 6, kR), -kPi * (j + 0.5) / 20, zc));
    for (int j = 0; j < 100; ++j) add(s, kSmall, kRs, at(ring_centre(3, 6, kR), -kPi * (j + 0.5) / 100, zc));
  }
  for (double zc : {-0.0325, -0.0275, -0.0225})
    for (int j = 0; j < 100; ++j) add(s, kSmall, kRs, at(ring_centre(3, 6, kR), -kPi * (j + 0.5) / 100, zc));
  const SegregationProfile prof = segregation_profile(s, kR, kL, {});
  EXPECT_NEAR(wave_front_v1(prof, FrontParams{}), -0.0225 + 0.1 * 0.005, 1e-15);  // round-off
}

TEST(PenetrationDepth, MostNegativeSliceAboveTheFraction) {
  // 0.05 exactly does not exceed 0.05; the first slice above it is at -0.2.
  const auto prof = profile(std::vector<double>(6, 0.0), kAllTwo, {0.0, 0.05, 0.2, 0.6, 0.9, 1.0});
  EXPECT_EQ(penetration_depth(prof, FrontParams{}), -0.2);  // exact: a slice centre
  EXPECT_EQ(penetration_depth(prof, {0.1, 0.01}), -0.3);    // lower fraction reaches further
}

TEST(PenetrationDepth, ZeroWhenLargeParticlesStayInTheirHalf) {
  const auto prof = profile(std::vector<double>(6, 0.0), kAllTwo, {0.0, 0.0, 0.01, 0.04, 0.9, 1.0});
  EXPECT_EQ(penetration_depth(prof, FrontParams{}), 0.0);
}

TEST(WaveFrontV1, InvalidProfileThrows) {
  auto prof = profile({0.0, 0.05, 0.3, 0.6, 0.9, 0.9}, kAllTwo);
  prof.q.pop_back();
  EXPECT_THROW(wave_front_v1(prof, FrontParams{}), std::invalid_argument);
  auto unsorted = profile({0.0, 0.05, 0.3, 0.6, 0.9, 0.9}, kAllTwo);
  std::swap(unsorted.z[0], unsorted.z[1]);
  EXPECT_THROW(penetration_depth(unsorted, FrontParams{}), std::invalid_argument);
  EXPECT_THROW(wave_front_v1(profile({0, 0, 0, 0, 0, 0}, kAllTwo), {1.5, 0.05}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Angle of repose

// Tolerance of the recovered angle. The synthetic bed is a random gas, so the top of each
// (column, axial bin) cell lies a random ~1.2 mm below the plane; the median over a column's 19
// bins scatters by sigma_h ~ 0.36 mm, and the least-squares slope over 16 columns 3.06 mm apart
// by sigma_h / sqrt(sum (x - mean x)^2) = 0.36 / 56.5 rad = 0.37 degrees. 1 degree is ~2.7
// sigma (measured: worst error 0.66 degrees over 140 beds at 0..38 degrees). A particle
// diameter over the fit width would allow 3.5 degrees.
constexpr double kAngleTolerance = 1.0;  // [degrees]

TEST(AngleOfRepose, RecoversAPlaneTiltedAtThirtyDegrees) {
  EXPECT_NEAR(angle_of_repose(tilted_bed(30.0, 0.0, 11), kR, kL), 30.0, kAngleTolerance);
}

TEST(AngleOfRepose, RecoversOtherAnglesAndEitherTiltDirection) {
  EXPECT_NEAR(angle_of_repose(tilted_bed(20.0, 0.0, 12), kR, kL), 20.0, kAngleTolerance);
  EXPECT_NEAR(angle_of_repose(tilted_bed(-38.0, 0.003, 13), kR, kL), 38.0, kAngleTolerance);
}

TEST(AngleOfRepose, FlatSurfaceReadsZero) {
  EXPECT_NEAR(angle_of_repose(tilted_bed(0.0, 0.0, 14), kR, kL), 0.0, kAngleTolerance);
}

TEST(AngleOfRepose, IgnoresFlyingParticlesAboveTheSurface) {
  // Flyers 2 to 10 large diameters above the 30-degree plane in about 40 % of the axial bins of
  // the left-hand columns (~1/3 of their cells), where a per-column maximum would flatten the
  // fit by several degrees.
  SimulationState s = tilted_bed(30.0, 0.0, 15);
  const double slope = std::tan(30.0 * kPi / 180.0), d = 2 * kRl;
  Rng rng(16);
  for (int j = 0; j < 60; ++j) {
    const double x = -0.7 * kR * rng.uniform();
    const double z = 0.5 * kL * (2 * rng.uniform() - 1) * 0.8;
    add(s, kSmall, kRs, Vec3(x, slope * x + d * (2 + 8 * rng.uniform()), z));
  }
  EXPECT_NEAR(angle_of_repose(s, kR, kL), 30.0, kAngleTolerance);
}

TEST(AngleOfRepose, DiscardsAColumnBuriedUnderASaltatingCloud) {
  // A cloud 4 large diameters above the surface over every axial bin of the column at
  // x = -0.6 R defeats that column's median; a plain least-squares line through it would be
  // ~3 degrees flatter. The robust line rejects the column (residual > 1.5 d).
  SimulationState s = tilted_bed(30.0, 0.0, 19);
  const double slope = std::tan(30.0 * kPi / 180.0), d = 2 * kRl, x = -0.6 * kR;
  for (int j = 0; j < 60; ++j) add(s, kSmall, kRs, Vec3(x, slope * x + 4 * d, -0.028 + 0.056 * (j + 0.5) / 60));
  EXPECT_NEAR(angle_of_repose(s, kR, kL), 30.0, kAngleTolerance);
}

TEST(AngleOfRepose, SkipsColumnsHoldingOnlyAFewStrayParticles) {
  // The bed is removed from the three left-most columns (x < -0.7 R + 3 * 1.4 R / 16); three
  // stray particles in each, their tops ~1.2 d above the bed's line (within the 1.5 d rejection
  // distance), must not count as surface: counted, they would flatten the fit by ~3 degrees.
  const SimulationState bed = tilted_bed(30.0, 0.0, 20);
  const double slope = std::tan(30.0 * kPi / 180.0), d = 2 * kRl, x_cut = -0.7 * kR + 3 * 1.4 * kR / 16;
  SimulationState s;
  for (std::size_t i = 0; i < bed.size(); ++i)
    if (bed.position[i].x() >= x_cut) add(s, bed.species[i], bed.radius[i], bed.position[i]);
  for (int c = 0; c < 3; ++c)
    for (int j = 0; j < 3; ++j) {
      const double x = -0.7 * kR + (c + 0.5) * 1.4 * kR / 16;
      add(s, kSmall, kRs, Vec3(x, slope * x + 0.5 * d, -0.02 + 0.02 * j));
    }
  EXPECT_NEAR(angle_of_repose(s, kR, kL), 30.0, kAngleTolerance);
}

TEST(AngleOfRepose, IgnoresParticlesNearTheEndCaps) {
  // A heap piled against each cap (within 2 d of it) leaves the angle bit-identical.
  const SimulationState bed = tilted_bed(30.0, 0.0, 17);
  SimulationState heaped = bed;
  for (int j = 0; j < 200; ++j) {
    const double x = -0.7 * kR + 1.4 * kR * (j + 0.5) / 200;
    add(heaped, kLarge, kRl, Vec3(x, 0.3 * kR, 0.5 * kL - 0.005));
    add(heaped, kLarge, kRl, Vec3(x, 0.3 * kR, -0.5 * kL + 0.005));
  }
  EXPECT_EQ(angle_of_repose(heaped, kR, kL), angle_of_repose(bed, kR, kL));  // exact: skipped
}

TEST(AngleOfRepose, NaNWhenTooFewColumnsAreFilled) {
  EXPECT_TRUE(std::isnan(angle_of_repose(SimulationState{}, kR, kL)));
  // A bed only within |x| < 0.05 R fills at most 2 of the 16 columns.
  SimulationState narrow;
  for (int j = 0; j < 2000; ++j) {
    const double x = 0.05 * kR * (2 * ((j * 37) % 200) / 200.0 - 1);
    add(narrow, kSmall, kRs, Vec3(x, -0.01 - 0.001 * (j % 7), 0.5 * kL * 0.8 * (2 * ((j * 13) % 100) / 100.0 - 1)));
  }
  EXPECT_TRUE(std::isnan(angle_of_repose(narrow, kR, kL)));
}

TEST(AngleOfRepose, IsDeterministic) {
  const SimulationState s = tilted_bed(30.0, 0.0, 18);
  EXPECT_EQ(angle_of_repose(s, kR, kL), angle_of_repose(s, kR, kL));  // bitwise
}
