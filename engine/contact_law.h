// Contact-law arithmetic: stateless functions and the closed forms of the linear
// spring-dashpot (docs/physics.md, "Closed forms"). SI units.
#pragma once

#include <cmath>
#include <numbers>

namespace segwave {

// Reduced mass of a pair [kg]; a wall is a body of infinite mass, so pass m_j = inf.
inline double effective_mass(double m_i, double m_j) {
  if (std::isinf(m_j)) return m_i;
  return m_i * m_j / (m_i + m_j);
}

// Damping ratio zeta of a linear spring-dashpot that gives restitution e (0 < e <= 1).
inline double damping_ratio(double restitution) {
  const double ln_e = std::log(restitution);
  return -ln_e / std::sqrt(std::numbers::pi * std::numbers::pi + ln_e * ln_e);
}

// gamma_n = 2 zeta sqrt(k_n m_eff) [kg/s].
inline double normal_damping(double k_n, double effective_mass, double restitution) {
  return 2.0 * damping_ratio(restitution) * std::sqrt(k_n * effective_mass);
}

// Contact duration of the undamped-to-zero-force linear contact, t_c = pi / (omega0 sqrt(1 - zeta^2)).
inline double contact_time(double k_n, double effective_mass, double restitution) {
  const double omega0 = std::sqrt(k_n / effective_mass);
  const double zeta = damping_ratio(restitution);
  return std::numbers::pi / (omega0 * std::sqrt(1.0 - zeta * zeta));
}

// Largest omega0 * dt for which an explicit integrator stays stable on one damped contact,
// where `damping_weight` kappa says how much the integrator's error weighs the dashpot: the
// step map has the eigenvalue -1 where (omega0 dt)^2 / 4 + kappa zeta omega0 dt = 1, so
// omega0 dt < 2 (sqrt(1 + kappa^2 zeta^2) - kappa zeta). kappa = 1: velocity Verlet (force at
// the half-step velocity); kappa = 2: predictor Verlet (force at v_n + dt a_n). docs/physics.md.
inline double explicit_stability_limit(double zeta, double damping_weight) {
  const double kz = damping_weight * zeta;
  return 2.0 * (std::sqrt(1.0 + kz * kz) - kz);
}

// Velocity Verlet's limit: 2 (sqrt(1 + zeta^2) - zeta).
inline double verlet_stability_limit(double zeta) { return explicit_stability_limit(zeta, 1.0); }

struct NormalLaw {
  double k_n;      // normal stiffness [N/m]
  double gamma_n;  // normal damping [kg/s]
  bool clip_attraction;
};

// Linear spring-dashpot normal force of the seed paper, eq. (1); positive = repulsive [N].
// normal_speed = (v_i - v_j) . n with n pointing from j to i (negative when approaching).
inline double normal_force(const NormalLaw& law, double overlap, double normal_speed) {
  const double f = law.k_n * overlap - law.gamma_n * normal_speed;
  return (law.clip_attraction && f < 0.0) ? 0.0 : f;
}

}  // namespace segwave
