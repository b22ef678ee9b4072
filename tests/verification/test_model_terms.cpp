// Model terms a scene may switch (docs/physics.md, "Model terms"): the viscous wall law
// (contact.wall_friction = "viscous") against the seed's static-friction spring, and particles
// without rotation (contact.rotation = false), against closed forms. The viscous law's slip decay
// is in test_predictor.cpp (with both integrators), gross sliding with either law and without
// rotation in test_oblique_impact.cpp; here the history, sliding to rest without rotation, and
// the stability limits that follow the switches.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "contact_law.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// The viscous wall law keeps no history: a sphere that rests on the mantle and slides along it
// leaves every wall spring at exactly zero, where the spring law stores a non-zero one.
TEST(ViscousWallLaw, KeepsNoTangentialHistory) {
  for (const WallFriction law : {WallFriction::viscous, WallFriction::spring}) {
    SimulationParams p;
    p.numerics.threads = 1;
    p.contact.wall_friction = law;
    const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge);
    Simulation sim(make_state(
        p, {{kLarge, Vec3(0, -(p.drum.radius - r + m * p.drum.gravity / p.contact.k_n), 0), Vec3(0, 0, 0.05)}}));
    sim.run(200, /*omega_on=*/false);
    ASSERT_GT(sim.last_stats().wall_contacts, 0);
    const bool zero = sim.state().wall_spring[kMantle][0] == Vec3::Zero();
    EXPECT_EQ(zero, law == WallFriction::viscous) << wall_friction_name(law);
  }
}

// ---------------------------------------------------------------------------------------------
// Without rotation a sphere launched along the axis on the resting mantle does not start to
// roll: kinetic friction mu m g decelerates it at mu g, the slip (now the velocity itself)
// vanishes at t = u0 / (mu g) (20 ms at 0.1 m/s; with rotation it rolls on at 5/7 u0 after
// 2 u0 / (7 mu g), test_rolling.cpp), and then the stuck spring holds it: the mean speed over
// 40 spring periods is zero up to the oscillation's amplitude mu g / omega_t, omega_t =
// sqrt(k_s / m) (4.4e-3 u0), over pi times the window's periods: 3.5e-5 u0 at most (the window
// is not a whole number of periods).
struct StoppingRun {
  double u0 = 0.1, t_stop = 0, t_stuck = -1, mean_speed = 0, dt = 0, mu_g = 0;
  double max_spin = 0;
};

const StoppingRun& stopping_run() {
  static const StoppingRun run = [] {
    StoppingRun out;
    SimulationParams p;
    p.numerics.threads = 1;
    p.contact.rotation = false;
    const double m = sphere_mass(p, kLarge), r = sphere_radius(p, kLarge), g = p.drum.gravity;
    Simulation sim(make_state(p, {{kLarge, Vec3(0, -(p.drum.radius - r + m * g / p.contact.k_n), 0),
                                   Vec3(0, 0, out.u0)}}));
    out.dt = sim.constants().dt;
    out.mu_g = p.contact.mu_pw * g;
    out.t_stop = out.u0 / out.mu_g;
    const double period = 2.0 * std::numbers::pi / std::sqrt(p.contact.k_s_ratio * p.contact.k_n / m);
    const auto steps_for = [&](double t) { return static_cast<int64_t>(t / out.dt); };
    const int64_t settle = steps_for(1.5 * out.t_stop), window = steps_for(40 * period);
    double sum = 0;
    for (int64_t k = 0; k < settle + window; ++k) {
      sim.step(/*omega_on=*/false);
      const SimulationState& s = sim.state();
      if (out.t_stuck < 0 && s.velocity[0].z() < 1e-3 * out.u0) out.t_stuck = s.time;
      out.max_spin = std::max(out.max_spin, s.omega[0].norm());
      if (k >= settle) sum += s.velocity[0].z();
    }
    out.mean_speed = sum / static_cast<double>(window);
    return out;
  }();
  return run;
}

// The speed falls at mu g and crosses 1e-3 u0 that much before t_stop, found within one dt.
TEST(SlidingWithoutRotation, StopsAfterLaunchSpeedOverMuG) {
  const StoppingRun& run = stopping_run();
  EXPECT_NEAR(run.t_stuck, run.t_stop - 1e-3 * run.u0 / run.mu_g, 1.01 * run.dt);
}

TEST(SlidingWithoutRotation, EndsAtRestInsteadOfRollingOn) {
  const StoppingRun& run = stopping_run();
  EXPECT_NEAR(run.mean_speed, 0.0, 3.5e-5 * run.u0);
  EXPECT_EQ(run.max_spin, 0.0);
}

// ---------------------------------------------------------------------------------------------
// The stability limits follow the switches (docs/physics.md, "Where methods fail"): the viscous
// wall law replaces the spring's limit by its own, gamma_s,w dt / m_t < 2 / kappa, and without
// rotation the tangential mass m_t is m (m_eff) instead of 2/7 of it.
TEST(StabilityLimitsOfModelTerms, FollowTheWallLawTheRotationAndTheIntegrator) {
  const auto limit_named = [](const SimulationParams& p, const std::string& prefix) {
    const bool present[kNumSpecies] = {true, true};
    for (const StabilityLimit& l : stability_limits(derive_constants(p, present)))
      if (l.name.rfind(prefix, 0) == 0) return l;
    return StabilityLimit{"", "", 0, 0, -1};
  };
  SimulationParams p = isolated_params();
  p.numerics.dt = 1e-6;
  const StabilityLimit spring = limit_named(p, "wall tangential spring");
  ASSERT_GT(spring.max_dt, 0);
  EXPECT_LT(limit_named(p, "viscous wall tangential").max_dt, 0) << "the spring law has no viscous wall limit";
  p.contact.wall_friction = WallFriction::viscous;
  const StabilityLimit wall = limit_named(p, "viscous wall tangential");
  EXPECT_LT(limit_named(p, "wall tangential spring").max_dt, 0) << "the viscous law has no spring limit";
  // Smallest species (small, 2 mm): m_t = 2/7 m, gamma_s,w = gamma_n,w.
  const double m = sphere_mass(p, kSmall);
  const double gamma = normal_damping(p.contact.k_n, m, p.contact.restitution_pw);
  EXPECT_NEAR(wall.max_dt, 2.0 * (2.0 / 7.0) * m / gamma, 1e-12 * wall.max_dt);  // independent arithmetic
  p.contact.rotation = false;
  EXPECT_NEAR(limit_named(p, "viscous wall tangential").max_dt, 3.5 * wall.max_dt, 1e-12 * wall.max_dt);
  const double rolling_pair = limit_named(isolated_params(), "viscous tangential").max_dt;
  EXPECT_NEAR(limit_named(p, "viscous tangential").max_dt, 3.5 * rolling_pair, 1e-12 * rolling_pair);
  p.numerics.integrator = Integrator::predictor_verlet;  // the dissipative forces weigh double
  EXPECT_NEAR(limit_named(p, "viscous wall tangential").max_dt, 0.5 * 3.5 * wall.max_dt, 1e-12 * wall.max_dt);
}

}  // namespace
