// Stored reference state_hash values: a small rotating drum run for a fixed number of steps
// with each pair kernel must end in exactly these states. Every other determinism test compares
// the build with itself (thread counts, kernels, run splits, restarts); this one compares it
// with the physics as it was when the constants were recorded, so that a deterministic change
// of the arithmetic (a term, a coefficient, the order of a sum, an integrator's update) cannot
// pass unnoticed.
//
// CHANGING THESE CONSTANTS needs a stated physical reason in the commit message: which term or
// which operation changed, and why the new results are right (or, for a change that only
// reorders arithmetic, why the physics is the same). A change that should not alter results
// (a refactoring, a speed-up) must leave them as they are. Print the current values with
// scripts/regenerate-reference-hash. They are the same for both kernels (their lanes perform
// the scalar law's operations, engine/pair_kernel.h), for any thread count, and for every
// x86-64 CPU; with -ffp-contract=off and no fast-math they depend on the toolchain only through
// std::log in the damping coefficients (the C library's): should a new toolchain change them,
// that is the reason to state ("libm's log differs in the last bit", shown by the coefficients).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "scene.h"
#include "simulation.h"
#include "test_support.h"

using namespace segwave;

namespace {

struct HashScene {
  const char* name;
  Integrator integrator;
  WallFriction wall;
  bool rotation;
  bool clip;
  bool own_coefficients;  // gamma_s_ratio, mu_pp, mu_pw, k_s_ratio off their defaults, all different
  uint64_t expected;      // state_hash after kSteps steps
};

// Each compile-time variant of the particle pass (integrator x wall law) once, and the runtime
// switches (rotation, clip_attraction) on and off among them. The first scene is the paper's
// model; two others set each tangential coefficient to a value of its own, so that one used in
// the place of another (gamma_n for gamma_s, mu_pp for mu_pw) changes the state.
constexpr HashScene kScenes[] = {
    {"VelocityVerletSpring", Integrator::velocity_verlet, WallFriction::spring, true, false, false,
     0x36085df6970b23cfULL},
    {"PredictorVerletSpringClipped", Integrator::predictor_verlet, WallFriction::spring, true, true, true,
     0x320895c71992d636ULL},
    {"VelocityVerletViscousNoRotation", Integrator::velocity_verlet, WallFriction::viscous, false, false, false,
     0x622afe037314635dULL},
    {"PredictorVerletViscous", Integrator::predictor_verlet, WallFriction::viscous, true, false, true,
     0xf86470aed52420c4ULL},
};

constexpr int64_t kSteps = 2000;

// 300 spheres (220 small of twice the large ones' density, 80 large) placed in a drum of 24 mm
// diameter that turns from the first step at 3 rad/s; k_n scaled by 0.01 (dt 10x the paper's),
// so that in 2,000 steps (0.08 s) the placed lattice falls, collapses onto the mantle and is
// dragged along it: several hundred contacts, every wall surface touched, many list rebuilds.
// The length, 24.54 mm, puts the large spheres' last lattice layer as close to the high cap as
// the small ones' first is to the low cap, so that both caps are touched.
SimulationParams reference_params(const HashScene& scene) {
  SimulationParams p = test_support::small_test_drum(0.012, 0.02454);
  p.drum.omega = 3.0;
  p.scene.n_small = 220;
  p.scene.n_large = 80;
  p.numerics.stiffness_scale = 0.01;
  p.numerics.threads = 1;
  p.numerics.integrator = scene.integrator;
  p.contact.wall_friction = scene.wall;
  p.contact.rotation = scene.rotation;
  p.contact.clip_attraction = scene.clip;
  if (scene.own_coefficients) {
    p.contact.gamma_s_ratio = 0.6;
    p.contact.mu_pp = 0.4;
    p.contact.mu_pw = 0.3;
    p.contact.k_s_ratio = 0.25;
  }
  return p;
}

class ReferenceStateHash : public ::testing::TestWithParam<std::string> {};

TEST_P(ReferenceStateHash, IsTheStoredConstantForEveryScene) {
  const std::string kernel = GetParam();
  if (kernel == "avx2" && !__builtin_cpu_supports("avx2"))
    GTEST_SKIP() << "this CPU has no AVX2: the AVX2 kernel cannot run here (the SSE2 case checks the same constants)";
  const char* before = std::getenv("SEGWAVE_SIMD");
  const std::string saved = before ? before : "";
  for (const HashScene& scene : kScenes) {
    setenv("SEGWAVE_SIMD", kernel.c_str(), 1);
    Simulation sim(place_particles(reference_params(scene)));
    if (before) setenv("SEGWAVE_SIMD", saved.c_str(), 1); else unsetenv("SEGWAVE_SIMD");
    ASSERT_EQ(std::string(sim.simd_kernel()), kernel);
    sim.run(kSteps, /*omega_on=*/true);
    const SimulationState& s = sim.state();
    const uint64_t hash = state_hash(s);
    // The line scripts/regenerate-reference-hash collects.
    std::printf("reference_state_hash %s %s 0x%sULL\n", kernel.c_str(), scene.name, hex64(hash).c_str());
    std::printf("  (%lld list builds, %lld pair and %lld wall contacts in the last step)\n",
                static_cast<long long>(s.neighbor_builds), static_cast<long long>(sim.last_stats().pair_contacts),
                static_cast<long long>(sim.last_stats().wall_contacts));
    // The scene exercises what the constants guard.
    EXPECT_GE(s.neighbor_builds, 5) << scene.name;
    EXPECT_GE(sim.last_stats().pair_contacts, 300) << scene.name;
    EXPECT_GE(sim.last_stats().wall_contacts, 50) << scene.name;
    if (scene.wall == WallFriction::spring) {
      for (int w = 0; w < kNumWallSurfaces; ++w) {
        int loaded = 0;
        for (const Vec3& h : s.wall_spring[w]) loaded += h != Vec3::Zero();
        EXPECT_GE(loaded, 5) << scene.name << ": wall surface " << w << " must carry spring histories";
      }
    }
    EXPECT_EQ(hash, scene.expected)
        << scene.name << " (" << kernel << "): state_hash 0x" << hex64(hash) << ", stored 0x" << hex64(scene.expected)
        << ". The physics changed. If that is intended, state the physical reason in the commit message and "
           "update the constants (scripts/regenerate-reference-hash); if not, find what changed.";
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, ReferenceStateHash, ::testing::Values("sse2", "avx2"),
                         [](const auto& info) { return info.param; });

}  // namespace
