// Shared scaffolding of the physics verification tests: hand-built scenes of a few spheres,
// the closed forms that contact_law.h does not carry, and the impact experiments (run a
// contact to its end and measure restitution, contact time and the velocities after).
// SI units throughout.
#pragma once

#include <cstddef>
#include <vector>

#include "params.h"
#include "simulation.h"
#include "state.h"

namespace segwave::verification {

// One sphere of a hand-built scene; its id is its index in the list.
struct Body {
  int species = kLarge;
  Vec3 position = Vec3::Zero();  // [m]
  Vec3 velocity = Vec3::Zero();  // [m/s]
  Vec3 omega = Vec3::Zero();     // [rad/s]
};

// The paper's parameters with gravity off, the drum at rest and one thread: spheres near the
// drum centre then move freely until they touch each other.
SimulationParams isolated_params();

// A fresh state (no forces yet: the Simulation constructor computes them).
SimulationState make_state(const SimulationParams& p, const std::vector<Body>& bodies);

// Place of the particle with stable identity `id` (arrays are re-sorted at list rebuilds).
std::size_t index_of(const SimulationState& s, int id);

double sphere_mass(const SimulationParams& p, int species);    // [kg]
double sphere_radius(const SimulationParams& p, int species);  // [m]

// Restitution realised by the linear spring-dashpot when F_n is clipped at zero: the contact
// then ends when the force vanishes, at omega_d t = pi - 2 asin(zeta), where the separation
// speed is at its maximum, e exp(2 zeta asin(zeta) / sqrt(1 - zeta^2)).
double clipped_restitution(double restitution);

// integral |F_n| dt / (m_eff v_n) over one unclipped contact: (1 + e) + 2 (e_clip - e). The
// dashpot pulls after omega_d t = pi - 2 asin(zeta); a Coulomb cap mu |F_n| keeps resisting the
// slip there, so the tangential impulse of gross sliding is mu times this, not mu (1 + e).
double unclipped_absolute_normal_impulse(double restitution);

// Spectral radius of one velocity-Verlet step (force at the half-step velocity) of the damped
// oscillator x'' + 2 zeta omega0 x' + omega0^2 x = 0, as a function of w = omega0 dt.
double verlet_growth_factor(double omega0_dt, double zeta);
// The same for either integrator: predictor Verlet's step (force at v* = v_n + dt a_n) is a
// map of (x, dt v, dt^2 a), whose eigenvalues are found numerically.
double growth_factor(Integrator integrator, double omega0_dt, double zeta);

// Total energy [J]: translational and rotational kinetic, gravitational m g y, and the elastic
// energy k_n delta^2 / 2 of every particle-particle and particle-wall overlap (brute force, so
// for a handful of particles only).
double total_energy(const Simulation& sim);
// Total linear momentum [kg m/s] and the sum of the momentum magnitudes (its natural scale).
Vec3 total_momentum(const Simulation& sim);
double momentum_scale(const Simulation& sim);

struct ImpactResult {
  double restitution = 0;   // normal separation speed after / approach speed before
  double contact_time = 0;  // [s] time the bodies overlap, from the free flights before and after
  Vec3 velocity[2];         // [m/s] of body 0 (and 1) after the contact
  Vec3 omega[2];            // [rad/s]
};

// Head-on collision of a sphere of species_a (at -x, moving +x) with one of species_b (at +x,
// moving -x), centre-of-mass frame, relative approach speed `approach_speed`. The first overlap
// falls `phase` (in (0, 1)) of a step after a step boundary. dt = t_c(pair) / steps_per_contact.
ImpactResult simulate_head_on(SimulationParams p, int species_a, int species_b, double approach_speed,
                              double steps_per_contact, double phase = 0.5);

// A sphere hitting a resting wall: the high cap (normal speed along +z, tangential along +x) or
// the mantle (normal along +x at y = z = 0, tangential along +z). dt = t_c(sphere-wall) /
// steps_per_contact; results in the same frame (restitution from the normal components).
enum class Wall { cap, mantle };
ImpactResult simulate_wall_impact(SimulationParams p, int species, Wall wall, double normal_speed,
                                  double tangential_speed, double steps_per_contact, double phase = 0.5);

// Oblique collision of two equal spheres in the centre-of-mass frame: body 0 moves with
// (+normal_speed, +tangential_speed, 0), body 1 with the opposite velocity; offset along y so that
// the line of centres is along x half way through the contact (the tilt of the normal then
// cancels to first order). dt = t_c(pair) / steps_per_contact.
ImpactResult simulate_oblique_pair(SimulationParams p, int species, double normal_speed, double tangential_speed,
                                   double steps_per_contact);

}  // namespace segwave::verification
