// Determinism contract: same inputs, same bits, for any thread count and from run to run.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "scene.h"
#include "small_scene.h"

using namespace segwave;

namespace {

// Runs a freshly placed bed (falling, then rotating) for `steps`: many neighbour rebuilds.
SimulationState run_small(int threads, int64_t steps, Integrator integrator = Integrator::velocity_verlet,
                          uint64_t seed = 1) {
  SimulationParams p = test_scenes::small_drum();
  p.numerics.threads = threads;
  p.numerics.integrator = integrator;
  p.scene.seed = seed;
  Simulation sim(place_particles(p));
  sim.run(steps / 2, /*omega_on=*/false);
  sim.run(steps - steps / 2, /*omega_on=*/true);
  return sim.state();
}

template <typename T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

void expect_identical(const SimulationState& a, const SimulationState& b) {
  EXPECT_TRUE(same_bits(a.id, b.id)) << "particle order differs";
  EXPECT_TRUE(same_bits(a.position, b.position)) << "positions differ";
  EXPECT_TRUE(same_bits(a.velocity, b.velocity)) << "velocities differ";
  EXPECT_TRUE(same_bits(a.omega, b.omega)) << "angular velocities differ";
  EXPECT_TRUE(same_bits(a.force, b.force)) << "forces differ";
  for (int w = 0; w < kNumWallSurfaces; ++w)
    EXPECT_TRUE(same_bits(a.wall_spring[w], b.wall_spring[w])) << "wall spring " << w << " differs";
  EXPECT_EQ(a.neighbor_builds, b.neighbor_builds);
  EXPECT_EQ(state_hash(a), state_hash(b));
}

constexpr int64_t kSteps = 6000;

}  // namespace

TEST(Determinism, OneTwoAndThreeThreadsGiveIdenticalBits) {
  const SimulationState one = run_small(1, kSteps);
  ASSERT_GT(one.neighbor_builds, 5) << "the run must span several neighbour-list rebuilds";
  expect_identical(one, run_small(2, kSteps));
  expect_identical(one, run_small(3, kSteps));
}

// The pair kernel runs two contacts per instruction on SSE2 and four on AVX2; each lane does
// the scalar law's operations, so the two must agree to the bit (engine/pair_kernel.h).
TEST(Determinism, Sse2AndAvx2PairKernelsGiveIdenticalBits) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this CPU has no AVX2";
  const char* before = std::getenv("SEGWAVE_SIMD");
  const std::string saved = before ? before : "";
  setenv("SEGWAVE_SIMD", "sse2", 1);
  const SimulationState sse2 = run_small(2, kSteps);
  setenv("SEGWAVE_SIMD", "avx2", 1);
  const SimulationState avx2 = run_small(3, kSteps);
  if (before) setenv("SEGWAVE_SIMD", saved.c_str(), 1); else unsetenv("SEGWAVE_SIMD");
  expect_identical(sse2, avx2);
}

TEST(Determinism, UnknownSimdKernelIsRefused) {
  setenv("SEGWAVE_SIMD", "avx9", 1);
  try {
    run_small(1, 10);
    unsetenv("SEGWAVE_SIMD");
    FAIL() << "SEGWAVE_SIMD=avx9 was accepted";
  } catch (const std::invalid_argument& e) {
    unsetenv("SEGWAVE_SIMD");
    EXPECT_NE(std::string(e.what()).find("SEGWAVE_SIMD = avx9: allowed values are auto, sse2, avx2"), std::string::npos)
        << e.what();
  }
}

TEST(Determinism, SymplecticEulerIsThreadCountIndependentToo) {
  const SimulationState one = run_small(1, kSteps, Integrator::symplectic_euler);
  expect_identical(one, run_small(3, kSteps, Integrator::symplectic_euler));
}

TEST(Determinism, SameSeedTwiceGivesIdenticalBits) {
  expect_identical(run_small(2, kSteps), run_small(2, kSteps));
}

TEST(Determinism, DifferentSeedGivesADifferentState) {
  EXPECT_NE(state_hash(run_small(2, 200, Integrator::velocity_verlet, 1)),
            state_hash(run_small(2, 200, Integrator::velocity_verlet, 2)));
}
