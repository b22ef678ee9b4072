#include "verification_helpers.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <Eigen/Eigenvalues>

#include "contact_law.h"

namespace segwave::verification {

SimulationParams isolated_params() {
  SimulationParams p;
  p.drum.gravity = 0.0;
  p.drum.omega = 0.0;
  p.numerics.threads = 1;
  return p;
}

SimulationState make_state(const SimulationParams& p, const std::vector<Body>& bodies) {
  SimulationState s;
  s.params = p;
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const Body& b = bodies[i];
    s.id.push_back(static_cast<int32_t>(i));
    s.species.push_back(static_cast<uint8_t>(b.species));
    s.radius.push_back(sphere_radius(p, b.species));
    s.position.push_back(b.position);
    s.velocity.push_back(b.velocity);
    s.omega.push_back(b.omega);
  }
  return s;
}

std::size_t index_of(const SimulationState& s, int id) {
  const auto it = std::find(s.id.begin(), s.id.end(), id);
  if (it == s.id.end()) throw std::out_of_range("no particle with id " + std::to_string(id));
  return static_cast<std::size_t>(it - s.id.begin());
}

double sphere_radius(const SimulationParams& p, int species) { return 0.5 * p.scene.species[species].diameter; }

double sphere_mass(const SimulationParams& p, int species) {
  const double d = p.scene.species[species].diameter;
  return p.scene.species[species].density * std::numbers::pi / 6.0 * d * d * d;
}

double clipped_restitution(double restitution) {
  const double zeta = damping_ratio(restitution);
  return restitution * std::exp(2.0 * zeta * std::asin(zeta) / std::sqrt(1.0 - zeta * zeta));
}

double unclipped_absolute_normal_impulse(double restitution) {
  return (1.0 + restitution) + 2.0 * (clipped_restitution(restitution) - restitution);
}

double verlet_growth_factor(double omega0_dt, double zeta) {
  // (x, dt u) with u the half-step velocity: x' = x + dt u, u' = u + dt a(x', u), so the step
  // matrix is [[1, 1], [-w^2, 1 - 2 zeta w - w^2]].
  const double w = omega0_dt;
  const double trace = 2.0 - 2.0 * zeta * w - w * w;
  const double det = 1.0 - 2.0 * zeta * w;
  const std::complex<double> root = std::sqrt(std::complex<double>(trace * trace - 4.0 * det, 0.0));
  return std::max(std::abs(0.5 * (trace + root)), std::abs(0.5 * (trace - root)));
}

double growth_factor(Integrator integrator, double omega0_dt, double zeta) {
  if (integrator == Integrator::velocity_verlet) return verlet_growth_factor(omega0_dt, zeta);
  // (X, V, B) = (x, dt v, dt^2 a): X' = X + V + B/2; V* = V + B; B' = -w^2 X' - 2 zeta w V*;
  // V' = V + (B + B') / 2.
  const double w = omega0_dt;
  Eigen::Matrix3d m;
  const Eigen::RowVector3d x_next(1.0, 1.0, 0.5), v_star(0.0, 1.0, 1.0);
  const Eigen::RowVector3d b_next = -w * w * x_next - 2.0 * zeta * w * v_star;
  m.row(0) = x_next;
  m.row(1) = Eigen::RowVector3d(0.0, 1.0, 0.5) + 0.5 * b_next;
  m.row(2) = b_next;
  return m.eigenvalues().cwiseAbs().maxCoeff();
}

double total_energy(const Simulation& sim) {
  const SimulationState& s = sim.state();
  const DerivedConstants& c = sim.constants();
  const double drum_radius = s.params.drum.radius, half_length = 0.5 * s.params.drum.length;
  const double g = s.params.drum.gravity;
  const auto elastic = [&](double overlap) { return overlap > 0.0 ? 0.5 * c.k_n * overlap * overlap : 0.0; };
  double energy = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int sp = s.species[i];
    const Vec3& x = s.position[i];
    const double r = s.radius[i];
    energy += 0.5 * c.mass[sp] * s.velocity[i].squaredNorm() + (c.rotation ? 0.5 / c.inv_inertia[sp] * s.omega[i].squaredNorm() : 0.0) +
              c.mass[sp] * g * x.y();
    energy += elastic(r - (drum_radius - std::hypot(x.x(), x.y()))) + elastic(r - (x.z() + half_length)) +
              elastic(r - (half_length - x.z()));
    for (std::size_t j = i + 1; j < s.size(); ++j) energy += elastic(r + s.radius[j] - (x - s.position[j]).norm());
  }
  return energy;
}

Vec3 total_momentum(const Simulation& sim) {
  const SimulationState& s = sim.state();
  Vec3 p = Vec3::Zero();
  for (std::size_t i = 0; i < s.size(); ++i) p += sim.constants().mass[s.species[i]] * s.velocity[i];
  return p;
}

double momentum_scale(const Simulation& sim) {
  const SimulationState& s = sim.state();
  double scale = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) scale += sim.constants().mass[s.species[i]] * s.velocity[i].norm();
  return scale;
}

namespace {

// Steps `sim` (walls at rest) until the gap (> 0: apart) has closed and opened again, then
// records the velocities of bodies 0 and 1 and the contact time. `t_in` is the analytic start
// of the overlap; `gap_rate` the gap's rate of change, constant in the free flight after.
template <typename Gap, typename GapRate>
ImpactResult run_through_contact(Simulation& sim, double t_in, int64_t max_steps, Gap gap, GapRate gap_rate) {
  bool touched = false;
  for (int64_t k = 0; k < max_steps; ++k) {
    sim.step(/*omega_on=*/false);
    const double g = gap(sim.state());
    if (g < 0.0) touched = true;
    if (touched && g > 0.0) {
      ImpactResult r;
      const SimulationState& s = sim.state();
      for (int id = 0; id < static_cast<int>(std::min<std::size_t>(2, s.size())); ++id) {
        r.velocity[id] = s.velocity[index_of(s, id)];
        r.omega[id] = s.omega[index_of(s, id)];
      }
      // Free flight after the contact: extrapolate the gap back to zero.
      const double t_out = s.time - g / gap_rate(s);
      r.contact_time = t_out - t_in;
      return r;
    }
  }
  throw std::runtime_error("contact did not end within the step budget");
}

double pair_gap(const SimulationState& s) {
  const std::size_t a = index_of(s, 0), b = index_of(s, 1);
  return (s.position[a] - s.position[b]).norm() - s.radius[a] - s.radius[b];
}

double pair_gap_rate(const SimulationState& s) {
  const std::size_t a = index_of(s, 0), b = index_of(s, 1);
  const Vec3 d = s.position[a] - s.position[b];
  return (s.velocity[a] - s.velocity[b]).dot(d.normalized());
}

}  // namespace

ImpactResult simulate_head_on(SimulationParams p, int species_a, int species_b, double approach_speed,
                              double steps_per_contact, double phase) {
  const double m_a = sphere_mass(p, species_a), m_b = sphere_mass(p, species_b);
  const double r_a = sphere_radius(p, species_a), r_b = sphere_radius(p, species_b);
  const double k_n = p.contact.k_n * p.numerics.stiffness_scale;
  const double t_c = contact_time(k_n, effective_mass(m_a, m_b), p.contact.restitution_pp);
  const double dt = t_c / steps_per_contact;
  p.numerics.dt = dt;
  const double gap0 = approach_speed * dt * (2.0 + phase);
  const double v_a = approach_speed * m_b / (m_a + m_b), v_b = approach_speed * m_a / (m_a + m_b);
  Simulation sim(make_state(p, {{species_a, Vec3(-r_a - 0.5 * gap0, 0, 0), Vec3(v_a, 0, 0)},
                                {species_b, Vec3(r_b + 0.5 * gap0, 0, 0), Vec3(-v_b, 0, 0)}}));
  ImpactResult r = run_through_contact(sim, gap0 / approach_speed, static_cast<int64_t>(10 * steps_per_contact) + 100,
                                       pair_gap, pair_gap_rate);
  r.restitution = (r.velocity[1].x() - r.velocity[0].x()) / approach_speed;
  return r;
}

ImpactResult simulate_wall_impact(SimulationParams p, int species, Wall wall, double normal_speed,
                                  double tangential_speed, double steps_per_contact, double phase) {
  const double m = sphere_mass(p, species), r = sphere_radius(p, species);
  const double k_n = p.contact.k_n * p.numerics.stiffness_scale;
  const double dt = contact_time(k_n, m, p.contact.restitution_pw) / steps_per_contact;
  p.numerics.dt = dt;
  const double gap0 = normal_speed * dt * (2.0 + phase);
  const double half_length = 0.5 * p.drum.length, drum_radius = p.drum.radius;
  Body body{species};
  if (wall == Wall::cap) {
    body.position = Vec3(0, 0, half_length - r - gap0);
    body.velocity = Vec3(tangential_speed, 0, normal_speed);
  } else {
    body.position = Vec3(drum_radius - r - gap0, 0, 0);
    body.velocity = Vec3(normal_speed, 0, tangential_speed);
  }
  Simulation sim(make_state(p, {body}));
  // Gap to the wall and its rate; the normal component is z for the cap, x for the mantle.
  const int axis = wall == Wall::cap ? 2 : 0;
  const auto gap = [&](const SimulationState& s) {
    return wall == Wall::cap ? half_length - s.position[0].z() - r
                             : drum_radius - r - std::hypot(s.position[0].x(), s.position[0].y());
  };
  const auto gap_rate = [&](const SimulationState& s) { return -s.velocity[0][axis]; };
  ImpactResult result =
      run_through_contact(sim, gap0 / normal_speed, static_cast<int64_t>(10 * steps_per_contact) + 100, gap, gap_rate);
  result.restitution = -result.velocity[0][axis] / normal_speed;
  return result;
}

ImpactResult simulate_oblique_pair(SimulationParams p, int species, double normal_speed, double tangential_speed,
                                   double steps_per_contact) {
  const double m = sphere_mass(p, species), r = sphere_radius(p, species);
  const double k_n = p.contact.k_n * p.numerics.stiffness_scale;
  const double t_c = contact_time(k_n, effective_mass(m, m), p.contact.restitution_pp);
  const double dt = t_c / steps_per_contact;
  p.numerics.dt = dt;
  // Separation d = x0 - x1 = (-D + 2 u_n t, -B + 2 u_t t): |d| = 2r at t_in, d_y = 0 at t_in + t_c / 2.
  const double t_in = 2.5 * dt;
  const double half_drift = tangential_speed * t_c;  // |d_y| at t_in
  const double big_d = std::sqrt(4.0 * r * r - half_drift * half_drift) + 2.0 * normal_speed * t_in;
  const double big_b = 2.0 * tangential_speed * (t_in + 0.5 * t_c);
  Simulation sim(make_state(p, {{species, Vec3(-0.5 * big_d, -0.5 * big_b, 0), Vec3(normal_speed, tangential_speed, 0)},
                                {species, Vec3(0.5 * big_d, 0.5 * big_b, 0), Vec3(-normal_speed, -tangential_speed, 0)}}));
  ImpactResult result =
      run_through_contact(sim, t_in, static_cast<int64_t>(10 * steps_per_contact) + 100, pair_gap, pair_gap_rate);
  result.restitution = (result.velocity[1].x() - result.velocity[0].x()) / (2.0 * normal_speed);
  return result;
}

}  // namespace segwave::verification
