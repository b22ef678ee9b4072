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

// A freshly placed small bed, not yet stepped.
SimulationState placed_small(Integrator integrator, int threads) {
  SimulationParams p = test_scenes::small_drum();
  p.numerics.integrator = integrator;
  p.numerics.threads = threads;
  return place_particles(p);
}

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

// Predictor Verlet keeps the half-step velocities in scratch arrays that are re-sorted with
// the particles at a rebuild and saved with the blow-up snapshot: the bits must not depend on
// the thread count either.
TEST(Determinism, PredictorVerletIsThreadCountIndependentToo) {
  const SimulationState one = run_small(1, kSteps, Integrator::predictor_verlet);
  ASSERT_GT(one.neighbor_builds, 5) << "the run must span several neighbour-list rebuilds";
  expect_identical(one, run_small(2, kSteps, Integrator::predictor_verlet));
  expect_identical(one, run_small(3, kSteps, Integrator::predictor_verlet));
}

// The model-term switches change the pass-2 code that runs (compile-time variants): still one
// thread's bits for any team.
TEST(Determinism, ViscousWallWithoutRotationIsThreadCountIndependentToo) {
  const auto run = [](int threads) {
    SimulationParams p = test_scenes::small_drum();
    p.numerics.threads = threads;
    p.numerics.integrator = Integrator::predictor_verlet;
    p.contact.wall_friction = WallFriction::viscous;
    p.contact.rotation = false;
    Simulation sim(place_particles(p));
    sim.run(kSteps / 2, /*omega_on=*/false);
    sim.run(kSteps / 2, /*omega_on=*/true);
    return sim.state();
  };
  const SimulationState one = run(1);
  for (const Vec3& w : one.omega) ASSERT_EQ(w, Vec3::Zero()) << "rotation off: the angular velocities stay zero";
  for (const auto& springs : one.wall_spring)
    for (const Vec3& h : springs) ASSERT_EQ(h, Vec3::Zero()) << "the viscous wall law keeps no history";
  expect_identical(one, run(2));
  expect_identical(one, run(3));
}

TEST(Determinism, SameSeedTwiceGivesIdenticalBits) {
  expect_identical(run_small(2, kSteps), run_small(2, kSteps));
}

TEST(Determinism, DifferentSeedGivesADifferentState) {
  EXPECT_NE(state_hash(run_small(2, 200, Integrator::velocity_verlet, 1)),
            state_hash(run_small(2, 200, Integrator::velocity_verlet, 2)));
}

// run(n) takes its steps in one parallel region without barriers between them (decisions a
// step late, docs/physics.md); step() takes one per region. Both, and any split of the steps
// into calls, must give the same bits, across list rebuilds and with both integrators.
TEST(Determinism, RunOfManyStepsEqualsOneStepAtATime) {
  for (const Integrator integrator : {Integrator::velocity_verlet, Integrator::predictor_verlet}) {
    const SimulationState placed = placed_small(integrator, 2);
    constexpr int64_t kRunSteps = 2500;
    Simulation whole{SimulationState(placed)};
    whole.run(kRunSteps, /*omega_on=*/false);
    Simulation single{SimulationState(placed)};
    for (int64_t k = 0; k < kRunSteps; ++k) single.step(/*omega_on=*/false);
    SimulationState uneven_state = placed;
    uneven_state.params.numerics.threads = 3;
    Simulation uneven{std::move(uneven_state)};
    for (int64_t done = 0, chunk = 1; done < kRunSteps; done += chunk, chunk = chunk * 3 + 1)
      uneven.run(std::min(chunk, kRunSteps - done), /*omega_on=*/false);
    ASSERT_GT(whole.state().neighbor_builds - placed.neighbor_builds, 3) << "the run must span list rebuilds";
    expect_identical(single.state(), whole.state());
    expect_identical(single.state(), uneven.state());
    EXPECT_EQ(single.state().step, whole.state().step);
    EXPECT_EQ(single.last_stats().pair_contacts_total, whole.last_stats().pair_contacts_total);
    EXPECT_EQ(single.last_stats().pair_contacts, whole.last_stats().pair_contacts);
  }
}

// The thread count may change between calls of run() (`study bench --alternate` times one
// run in blocks of steps with alternating counts): the state must stay that of one thread.
TEST(Determinism, ChangingTheThreadCountBetweenCallsKeepsTheBits) {
  for (const Integrator integrator : {Integrator::velocity_verlet, Integrator::predictor_verlet}) {
    const SimulationState placed = placed_small(integrator, 1);
    constexpr int64_t kRunSteps = 3000;
    Simulation one{SimulationState(placed)};
    one.run(kRunSteps / 2, /*omega_on=*/false);
    one.run(kRunSteps - kRunSteps / 2, /*omega_on=*/true);
    Simulation mixed{SimulationState(placed)};
    const int counts[] = {2, 1, 3, 2, 1, 2};
    int64_t done = 0;
    for (int b = 0; done < kRunSteps; ++b) {
      mixed.set_threads(counts[b % 6]);
      // Blocks of 37 steps end between rebuilds, at them and inside balancing intervals.
      const int64_t block = std::min<int64_t>(37, kRunSteps - done);
      const int64_t to_half = kRunSteps / 2 - done;
      const int64_t before_half = to_half > 0 ? std::min(block, to_half) : 0;
      if (before_half > 0) mixed.run(before_half, /*omega_on=*/false);
      if (block > before_half) mixed.run(block - before_half, /*omega_on=*/true);
      done += block;
    }
    ASSERT_GT(one.state().neighbor_builds - placed.neighbor_builds, 3) << "the run must span list rebuilds";
    expect_identical(one.state(), mixed.state());
    EXPECT_EQ(one.last_stats().pair_contacts_total, mixed.last_stats().pair_contacts_total);
  }
}

TEST(Determinism, NegativeThreadCountIsRefused) {
  Simulation sim(placed_small(Integrator::velocity_verlet, 1));
  try {
    sim.set_threads(-1);
    FAIL() << "set_threads(-1) was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("threads = -1: must be >= 0"), std::string::npos) << e.what();
  }
}
