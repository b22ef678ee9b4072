// Conservation laws: energy of an elastic frictionless box of spheres, exact free fall under
// velocity Verlet, and the linear momentum of a free cluster with damping and friction on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "rng.h"
#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// Twelve spheres of both species on a 2 x 2 x 3 lattice in a small closed drum (R = 8 mm,
// L = 16 mm), random velocities up to 0.3 m/s and spins up to 50 rad/s, gravity on.
Simulation elastic_box(double steps_per_contact) {
  SimulationParams p;
  p.numerics.threads = 1;
  p.drum.radius = 0.008;
  p.drum.length = 0.016;
  p.contact.restitution_pp = 1.0;  // gamma_n = 0
  p.contact.restitution_pw = 1.0;
  p.contact.mu_pp = 0.0;           // no tangential force at all
  p.contact.mu_pw = 0.0;
  p.numerics.steps_per_contact = steps_per_contact;
  Rng rng(7);
  const auto centred = [&] { return rng.uniform() - 0.5; };
  std::vector<Body> bodies;
  for (int ix = 0; ix < 2; ++ix)
    for (int iy = 0; iy < 2; ++iy)
      for (int iz = 0; iz < 3; ++iz) {
        Body b;
        b.species = (ix + iy + iz) % 2;
        b.position = Vec3(-0.0025 + 0.005 * ix, -0.0025 + 0.005 * iy, -0.005 + 0.005 * iz);
        b.velocity = 0.6 * Vec3(centred(), centred(), centred());
        b.omega = 100.0 * Vec3(centred(), centred(), centred());
        bodies.push_back(b);
      }
  return Simulation(make_state(p, bodies));
}

// e = 1, mu = 0: velocity Verlet is symplectic for the conservative forces left, so the energy
// (kinetic + m g y + elastic) only oscillates while contacts are open, by O((omega0 dt)^2) of the
// energy stored in them, with no drift. N = 50 steps per contact, 40,000 steps (0.046 s, about 40
// collisions with walls and each other): measured max deviation 7e-5 of the initial kinetic
// energy (1.1e-3 at N = 20). Tolerance 5e-4: above the oscillation, far below what a 1 % error
// per collision in e would accumulate.
TEST(ElasticBox, ConservesTotalEnergyOverManyCollisions) {
  Simulation sim = elastic_box(50);
  const double energy0 = total_energy(sim);
  double kinetic0 = 0;
  for (std::size_t i = 0; i < sim.state().size(); ++i) {
    const int sp = sim.state().species[i];
    kinetic0 += 0.5 * sim.constants().mass[sp] * sim.state().velocity[i].squaredNorm() +
                0.5 / sim.constants().inv_inertia[sp] * sim.state().omega[i].squaredNorm();
  }
  double max_deviation = 0;
  int64_t collisions = 0, previous_contacts = 0;
  for (int k = 0; k < 40000; ++k) {
    sim.step(/*omega_on=*/false);
    max_deviation = std::max(max_deviation, std::abs(total_energy(sim) - energy0));
    const int64_t contacts = sim.last_stats().pair_contacts + sim.last_stats().wall_contacts;
    collisions += std::max<int64_t>(0, contacts - previous_contacts);  // new contacts (a lower bound)
    previous_contacts = contacts;
  }
  ASSERT_GE(collisions, 20);  // the test means nothing without many collisions
  EXPECT_LT(max_deviation, 5e-4 * kinetic0);
}

// Velocity Verlet integrates a constant force exactly: x_n = x0 + v0 t - g t^2 / 2 y. 5000 steps
// of 1e-5 s from y = 20 mm. Round-off only: each step rounds x by at most half an ulp of 0.02 m
// (1.7e-18 m), and carries the velocity's rounding (below) along: worst case 1.6e-14 m if every
// rounding went the same way; measured 9e-16 m. Tolerance 5e-14 m.
TEST(FreeFall, FollowsTheParabolaToRoundOff) {
  SimulationParams p;
  p.numerics.threads = 1;
  p.numerics.dt = 1e-5;
  const Vec3 x0(0.001, 0.02, -0.002), v0(0.01, 0.02, -0.01);
  Simulation sim(make_state(p, {{kLarge, x0, v0}}));
  const int steps = 5000;
  sim.run(steps, /*omega_on=*/false);
  const double t = steps * p.numerics.dt;
  const Vec3 expected = x0 + v0 * t - 0.5 * p.drum.gravity * t * t * Vec3::UnitY();
  const Vec3 x = sim.state().position[0];
  EXPECT_NEAR(x.x(), expected.x(), 5e-14);
  EXPECT_NEAR(x.y(), expected.y(), 5e-14);
  EXPECT_NEAR(x.z(), expected.z(), 5e-14);
}

TEST(FreeFall, GainsVelocityGTimesTimeToRoundOff) {
  SimulationParams p;
  p.numerics.threads = 1;
  p.numerics.dt = 1e-5;
  Simulation sim(make_state(p, {{kLarge, Vec3(0, 0.02, 0), Vec3::Zero()}}));
  const int steps = 5000;
  sim.run(steps, /*omega_on=*/false);
  // 10,000 half kicks of 4.9e-5 m/s, each rounding by at most half an ulp of 0.49 m/s
  // (2.8e-17 m/s): 2.8e-13 m/s if every rounding went the same way; measured 4.4e-14.
  EXPECT_NEAR(sim.state().velocity[0].y(), -p.drum.gravity * steps * p.numerics.dt, 3e-13);
}

// Eight spheres of both species converging on the drum centre with random spins: damping,
// viscous friction and rotation on, gravity off, no wall within reach. Every pair force is added
// to one sphere and subtracted from the other, so only the summation's round-off changes the
// total momentum: measured 1.6e-16 of sum m |v|; tolerance 1e-14.
TEST(FreeCluster, ConservesTotalLinearMomentumToRoundOff) {
  SimulationParams p = isolated_params();
  Rng rng(3);
  const auto centred = [&] { return rng.uniform() - 0.5; };
  std::vector<Body> bodies;
  for (int ix = 0; ix < 2; ++ix)
    for (int iy = 0; iy < 2; ++iy)
      for (int iz = 0; iz < 2; ++iz) {
        const Vec3 corner(ix - 0.5, iy - 0.5, iz - 0.5);
        Body b;
        b.species = (ix + 2 * iy + iz) % 2;
        b.position = 0.0032 * corner;
        b.velocity = -0.2 * corner + 0.1 * Vec3(centred(), centred(), centred());
        b.omega = 200.0 * Vec3(centred(), centred(), centred());
        bodies.push_back(b);
      }
  Simulation sim(make_state(p, bodies));
  const Vec3 momentum0 = total_momentum(sim);
  const double scale = momentum_scale(sim);
  int64_t pair_contact_steps = 0, wall_contact_steps = 0;
  double max_deviation = 0;
  for (int k = 0; k < 3000; ++k) {
    sim.step(/*omega_on=*/false);
    pair_contact_steps += sim.last_stats().pair_contacts;
    wall_contact_steps += sim.last_stats().wall_contacts;
    max_deviation = std::max(max_deviation, (total_momentum(sim) - momentum0).norm());
  }
  ASSERT_GT(pair_contact_steps, 100);  // many collisions happened
  ASSERT_EQ(wall_contact_steps, 0);    // and the system stayed closed
  EXPECT_LT(max_deviation, 1e-14 * scale);
}

}  // namespace
