// The contact laws (docs/physics.md, "The model"): stateless arithmetic, written once over a lane
// type (Lanes) so that the pair kernel's SIMD lanes, the walls and the divider evaluate the same
// law with the same IEEE operations; and the closed forms of the linear spring-dashpot
// (docs/physics.md, "Closed forms"). SI units. Adding a law: docs/architecture.md.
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

// The operations the laws below are written in, for T = double (one contact: the walls, the
// divider, tests) and for a SIMD pack of the pair kernel (W contacts, engine/pair_kernel_impl.h),
// which brings them as its own static members. Each is one IEEE operation or a pure bit
// selection, so a law's lanes round exactly as its scalar evaluation.
template <class T>
struct Lanes : T {};
template <>
struct Lanes<double> {
  static double set1(double x) { return x; }
  static bool lt(double a, double b) { return a < b; }
  static bool gt(double a, double b) { return a > b; }
  static double select(bool m, double a, double b) { return m ? a : b; }
  static double and_not(bool m, double a) { return m ? 0.0 : a; }  // +0 where m
  static double abs(double a) { return std::fabs(a); }
  static double sqrt(double a) { return std::sqrt(a); }
  static double neg(double a) { return -a; }
};

// The normal law of the seed paper, eq. (1): the linear spring-dashpot F_n = k_n delta - gamma_n
// v_n, positive = repulsive [N]; `normal_speed` v_n is the relative velocity along the normal
// (negative when approaching). With `clip`, +0 where F_n < 0 (no attraction; -0 stays -0).
// Used by the particle pairs, the walls and the settling divider alike.
struct LinearSpringDashpot {
  template <class T>
  static T normal_force(T k_n, T gamma_n, T overlap, T normal_speed, bool clip) {
    using L = Lanes<T>;
    const T f = k_n * overlap - gamma_n * normal_speed;
    return clip ? L::and_not(L::lt(f, L::set1(0.0)), f) : f;
  }
};

// Viscous tangential law capped by Coulomb: F_t = -gamma_s u_t with u_t = u - v_n n the slip, then
// scaled onto |F_t| = mu |F_n| where it is larger (the scale is exactly 1 below the cap, so the
// force keeps its bits). u: relative velocity at the contact point, n: unit normal, v_n = u . n.
// The particle pairs' law, and the walls' with contact.wall_friction = "viscous".
struct ViscousCoulomb {
  template <class T>
  static void force(T gamma_s, T mu, T f_n, const T u[3], T normal_speed, const T n[3], T f_t[3]) {
    using L = Lanes<T>;
    T t[3];
    for (int k = 0; k < 3; ++k) t[k] = L::neg(gamma_s * (u[k] - normal_speed * n[k]));
    const T cap = mu * L::abs(f_n);
    const T t_sq = (t[0] * t[0] + t[1] * t[1]) + t[2] * t[2];
    const T sliding_scale = cap / L::sqrt(t_sq);  // inf or NaN when t_sq = 0: not selected
    const T scale = L::select(L::gt(t_sq, cap * cap), sliding_scale, L::set1(1.0));
    for (int k = 0; k < 3; ++k) f_t[k] = t[k] * scale;
  }
};

// Static-friction spring capped by Coulomb (the seed's F_s^pw, the walls' default law): a history
// h per contact, kept in the current tangent plane at its length, integrates the slip,
// h += dt u_t; F_t = -k_s h, and where |F_t| > mu |F_n| both are scaled onto the cap (the spring
// is truncated: h = -F_t / k_s). Scalar only: the history lives with the wall contact.
struct SpringCoulomb {
  static void force(double k_s, double mu, double f_n, const double slip[3], const double n[3], double dt,
                    double hist[3], double f_t[3]) {
    double h[3] = {hist[0], hist[1], hist[2]};
    const double h_n = (h[0] * n[0] + h[1] * n[1]) + h[2] * n[2];
    if (h_n != 0.0) {
      const double old_sq = (h[0] * h[0] + h[1] * h[1]) + h[2] * h[2];
      for (int k = 0; k < 3; ++k) h[k] -= h_n * n[k];
      const double new_sq = (h[0] * h[0] + h[1] * h[1]) + h[2] * h[2];
      if (new_sq > 0.0) {
        const double stretch = std::sqrt(old_sq / new_sq);
        for (int k = 0; k < 3; ++k) h[k] *= stretch;
      }
    }
    for (int k = 0; k < 3; ++k) h[k] += dt * slip[k];
    for (int k = 0; k < 3; ++k) f_t[k] = -k_s * h[k];
    const double cap = mu * std::fabs(f_n);
    const double f_t_sq = (f_t[0] * f_t[0] + f_t[1] * f_t[1]) + f_t[2] * f_t[2];
    if (f_t_sq > cap * cap) {
      const double scale = cap / std::sqrt(f_t_sq);
      for (int k = 0; k < 3; ++k) {
        f_t[k] *= scale;
        h[k] *= scale;
      }
    }
    for (int k = 0; k < 3; ++k) hist[k] = h[k];
  }
};

// The particle-particle law's parameters, per pair kind (species a + b: 0 small-small, 1
// small-large, 2 large-large), as the pair kernel reads them: the linear spring-dashpot normal law
// with the viscous-Coulomb tangential one.
struct PairLaw {
  double k_n = 0;          // [N/m]
  double mu = 0;           // Coulomb coefficient
  bool clip = false;       // contact.clip_attraction
  double gamma_n[3] = {};  // [kg/s]
  double gamma_s[3] = {};  // [kg/s]

  // The force of one contact (T = double) or of a pack's lanes: per_kind(array) is each lane's
  // entry of a per-kind array. Gives F_n and the tangential force F_t.
  template <class T, class PerKind>
  void force(const PerKind& per_kind, T overlap, const T u[3], T normal_speed, const T n[3], T& f_n,
             T f_t[3]) const {
    using L = Lanes<T>;
    f_n = LinearSpringDashpot::normal_force(L::set1(k_n), per_kind(gamma_n), overlap, normal_speed, clip);
    ViscousCoulomb::force(per_kind(gamma_s), L::set1(mu), f_n, u, normal_speed, n, f_t);
  }
};

}  // namespace segwave
