// Scene builder: counts, placement and settling of the paper's two-band initial condition.
#include <gtest/gtest.h>

#include <cmath>

#include "scene.h"
#include "small_scene.h"

using namespace segwave;

TEST(Scene, PaperCountsSplitAtEqualBedVolumes) {
  const ParticleCounts c = particle_counts(SimulationParams{});
  // PHYSICS.md: 13,300 particles at equal bed volumes are about 10,260 small and 3,040 large:
  // n_l = 13300 / (1 + (3/2)^3) = 3040.0 exactly.
  EXPECT_EQ(c.large, 3040);
  EXPECT_EQ(c.small, 10260);
}

TEST(Scene, ExplicitCountsAreUsedAsGiven) {
  SimulationParams p;
  p.scene.n_small = 10000;
  p.scene.n_large = 3300;
  const ParticleCounts c = particle_counts(p);
  EXPECT_EQ(c.small, 10000);
  EXPECT_EQ(c.large, 3300);
}

TEST(Scene, DerivedCountsFillHalfOfASmallDrum) {
  const SimulationParams p = test_scenes::small_drum();
  const ParticleCounts c = particle_counts(p);
  const double half_volume = M_PI * p.drum.radius * p.drum.radius * 0.5 * p.drum.length;
  const double v_small = M_PI / 6 * std::pow(p.scene.species[kSmall].diameter, 3);
  const double v_large = M_PI / 6 * std::pow(p.scene.species[kLarge].diameter, 3);
  // Rounding to whole particles: within one particle of the closed form.
  EXPECT_NEAR(c.small * v_small, 0.5 * 0.64 * half_volume, v_small);
  EXPECT_NEAR(c.large * v_large, 0.5 * 0.64 * half_volume, v_large);
}

TEST(Scene, TooManyParticlesIsAClearError) {
  SimulationParams p = test_scenes::small_drum();
  p.scene.n_small = 100000;
  p.scene.n_large = 10;
  try {
    place_particles(p);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("do not fit"), std::string::npos) << e.what();
  }
}

TEST(Scene, PlacementIsDeterministicFromTheSeed) {
  SimulationParams p = test_scenes::small_drum();
  const SimulationState a = place_particles(p), b = place_particles(p);
  EXPECT_EQ(state_hash(a), state_hash(b));
  p.scene.seed = 2;
  EXPECT_NE(state_hash(a), state_hash(place_particles(p)));
}

TEST(Scene, PlacementIsTwoBandsWithoutOverlapInsideTheDrum) {
  const SimulationParams p = test_scenes::small_drum();
  const SimulationState s = place_particles(p);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    const double r = s.radius[i];
    EXPECT_LE(std::hypot(x.x(), x.y()) + r, p.drum.radius) << "id " << s.id[i];
    EXPECT_LE(std::abs(x.z()) + r, 0.5 * p.drum.length) << "id " << s.id[i];
    if (s.species[i] == kSmall) {
      EXPECT_LT(x.z() + r, 0.0) << "small particle right of the interface";
    } else {
      EXPECT_GT(x.z() - r, 0.0) << "large particle left of the interface";
    }
    for (std::size_t j = i + 1; j < s.size(); ++j)
      ASSERT_GE((x - s.position[j]).norm(), r + s.radius[j]) << "ids " << s.id[i] << ", " << s.id[j];
  }
}

TEST(Scene, SettledBedIsAtRestHalfFullWithASharpInterface) {
  const SimulationParams p = test_scenes::small_drum();
  SettleReport rep;
  const Simulation sim = build_scene(p, &rep);
  std::printf("settled %zu particles: %.3f s simulated, %lld steps\n", sim.state().size(), rep.time,
              static_cast<long long>(rep.steps));
  const SimulationState& s = sim.state();
  EXPECT_LT(rep.rms_speed, rep.speed_threshold);
  EXPECT_EQ(rep.rms_speed, rms_speed(s));
  EXPECT_EQ(rep.speed_threshold, p.scene.settle_speed_fraction * std::sqrt(p.drum.gravity * 0.002));
  EXPECT_EQ(s.step, 0);  // t = 0 is when rotation starts
  EXPECT_EQ(s.time, 0.0);
  // Settling must be cheap next to a run of tens of seconds: well under one simulated second.
  EXPECT_LT(rep.time, 1.0);
  // At rest under its own weight the overlaps stay far below 1 % of d (m g / k_n ~ 1e-8 m per layer).
  EXPECT_LT(sim.last_stats().max_overlap_ratio, 0.01);
  int crossed = 0;
  double top = -1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double z = s.position[i].z();
    if ((s.species[i] == kSmall && z > 0) || (s.species[i] == kLarge && z < 0)) ++crossed;
    top = std::max(top, s.position[i].y() + s.radius[i]);
  }
  EXPECT_EQ(crossed, 0) << "no particle crosses z = 0 while settling";
  // Half-filled: the free surface lies near the axis, within two large diameters (wall
  // ordering and the assumed solid fraction 0.64 make the exact height uncertain).
  EXPECT_NEAR(top, 0.0, 2 * p.scene.species[kLarge].diameter);
}

// Issue 12: every density ratio of a sweep must start from an equally settled bed. The
// criterion is an rms speed against sqrt(g d_small), a scale without a density in it: beds of
// light (ratio 0.25) and heavy (ratio 3) small spheres stop at the same threshold and reach it
// within one check interval (200 steps, about 0.6 ms here, in which the speed falls by far less
// than half: measured ratios printed). The old threshold, a kinetic energy per particle against
// m_small g d_small, was 12x stricter at ratio 0.25 than at 3.
TEST(Scene, LightAndHeavySmallSpheresSettleToTheSameSpeedCriterion) {
  SettleReport light, heavy;
  const Simulation a = build_scene(test_scenes::small_drum(0.25), &light);
  const Simulation b = build_scene(test_scenes::small_drum(3.0), &heavy);
  std::printf("ratio 0.25: %.3f s, rms speed %.3g m/s; ratio 3: %.3f s, rms speed %.3g m/s; threshold %.3g m/s\n",
              light.time, light.rms_speed, heavy.time, heavy.rms_speed, light.speed_threshold);
  EXPECT_EQ(light.speed_threshold, heavy.speed_threshold);
  for (const SettleReport* r : {&light, &heavy}) {
    EXPECT_LT(r->rms_speed, r->speed_threshold);
    EXPECT_GT(r->rms_speed, 0.5 * r->speed_threshold) << "stopped more than one check interval late";
  }
  EXPECT_EQ(light.rms_speed, rms_speed(a.state()));
  EXPECT_EQ(heavy.rms_speed, rms_speed(b.state()));
}
