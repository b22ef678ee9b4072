// The time integrators (docs/physics.md, "Time integration"): each one policy type, and the list
// of them. Adding an integrator is this file alone: its enumerator, its policy and its entry in
// `Integrators`. The parameter names, the sweep files' choices, the stability limits (through
// damping_weight) and the engine's particle passes (engine/simulation.cpp) take it from the list.
//
// A policy provides:
//   id, name            its enumerator and its name in parameter files (numerics.integrator);
//   damping_weight      kappa of the explicit stability limits: how much the scheme's error
//                       weighs the dissipative forces (contact_law.h, explicit_stability_limit);
//   half_step_arrays    false: the velocity arrays hold what the positions moved with, and the
//                       forces see that; true: the forces see other velocities (held in the
//                       arrays between the kicks), and the half-step ones are kept apart (u, wu)
//                       for the wall spring's slip and the closing kick;
//   open(q, ...)        the opening kick and drift of component q (sv = dt/2 / m, sw = dt/2 / I;
//                       u, wu null where half_step_arrays is false).
// The closing kick is the same for every policy: v = v_half + sv F, w = w_half + sw T, from the
// half-step velocities (the arrays, or u and wu), with the forces at the new positions.
#pragma once

#include <cstddef>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace segwave {

enum class Integrator : int {
  velocity_verlet = 0,   // kick-drift-kick; velocity-dependent forces at the half-step velocity
  predictor_verlet = 1,  // the same positions; dissipative forces at v* = v_n + dt a_n (2nd order)
};

// Velocity Verlet (kick-drift-kick): v += (dt/2 / m) F; w += (dt/2 / I) T; x += dt v. The
// velocity-dependent forces see the half-step velocity: first order in the dashpots.
struct VelocityVerlet {
  static constexpr Integrator id = Integrator::velocity_verlet;
  static constexpr const char* name = "velocity_verlet";
  static constexpr double damping_weight = 1.0;
  static constexpr bool half_step_arrays = false;
  static void open(std::size_t q, double* __restrict x, double* __restrict v, double* __restrict w, double* /*u*/,
                   double* /*wu*/, const double* __restrict f, const double* __restrict t, double sv, double sw,
                   double dt) {
    v[q] = v[q] + sv * f[q];
    w[q] = w[q] + sw * t[q];
    x[q] = x[q] + dt * v[q];
  }
};

// Predictor Verlet: velocity Verlet's positions, with the forces evaluated at the predicted
// full-step velocities v* = v_n + dt a_n (second order in the dashpots):
//   u = v + (dt/2 / m) F;  x += dt u;  v = u + (dt/2 / m) F, and so for w.
struct PredictorVerlet {
  static constexpr Integrator id = Integrator::predictor_verlet;
  static constexpr const char* name = "predictor_verlet";
  static constexpr double damping_weight = 2.0;
  static constexpr bool half_step_arrays = true;
  static void open(std::size_t q, double* __restrict x, double* __restrict v, double* __restrict w,
                   double* __restrict u, double* __restrict wu, const double* __restrict f,
                   const double* __restrict t, double sv, double sw, double dt) {
    const double half_v = v[q] + sv * f[q], half_w = w[q] + sw * t[q];
    u[q] = half_v;
    wu[q] = half_w;
    x[q] = x[q] + dt * half_v;
    v[q] = half_v + sv * f[q];
    w[q] = half_w + sw * t[q];
  }
};

// Every integrator. Symplectic Euler was retired: as written it produced velocity Verlet's
// trajectory (the leapfrog identity); integrator_from_name says so.
using Integrators = std::tuple<VelocityVerlet, PredictorVerlet>;

// Calls f(Policy{}) with the policy of `id` and returns what it returns (f accepts every policy;
// an `id` outside the list, which parsing never gives, calls nothing and returns R{}).
template <class F>
decltype(auto) with_integrator(Integrator id, F&& f) {
  using R = std::invoke_result_t<F&, std::tuple_element_t<0, Integrators>>;
  return [&]<std::size_t... k>(std::index_sequence<k...>) -> R {
    if constexpr (std::is_void_v<R>) {
      (void)((std::tuple_element_t<k, Integrators>::id == id && (f(std::tuple_element_t<k, Integrators>{}), true)) ||
             ...);
    } else {
      R out{};
      (void)((std::tuple_element_t<k, Integrators>::id == id &&
              ((out = f(std::tuple_element_t<k, Integrators>{})), true)) ||
             ...);
      return out;
    }
  }(std::make_index_sequence<std::tuple_size_v<Integrators>>{});
}

// Calls f(Policy{}) for every integrator, in the list's order.
template <class F>
void for_each_integrator(F&& f) {
  std::apply([&](auto... policy) { (f(policy), ...); }, Integrators{});
}

// Every integrator's id, in the list's order.
inline std::vector<Integrator> all_integrators() {
  std::vector<Integrator> ids;
  for_each_integrator([&](auto policy) { ids.push_back(policy.id); });
  return ids;
}

// Every integrator's name, joined by `separator` ("velocity_verlet | predictor_verlet").
inline std::string integrator_list(const std::string& separator) {
  std::string out;
  for_each_integrator([&](auto policy) { out += (out.empty() ? "" : separator) + policy.name; });
  return out;
}

// kappa of the policy of `id` (its damping_weight).
inline double damping_weight(Integrator id) {
  return with_integrator(id, [](auto policy) { return policy.damping_weight; });
}

// Whether the policy of `id` keeps the half-step velocities apart (half_step_arrays).
inline bool keeps_half_step(Integrator id) {
  return with_integrator(id, [](auto policy) { return policy.half_step_arrays; });
}

}  // namespace segwave
