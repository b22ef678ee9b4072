#include "simulation.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <ranges>
#include <utility>
#include <sstream>

#include "contact_law.h"
#include "observables.h"
#include "block_scheduler.h"
#include "pair_kernel.h"

namespace segwave {

namespace {

const char* kSpeciesName[kNumSpecies] = {"small", "large"};
const char* kPairName[3] = {"small-small", "small-large", "large-large"};



std::string fmt(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

// validate() is in param_table.cpp: the ranges of the parameter table and the rules between
// parameters.

DerivedConstants derive_constants(const SimulationParams& p, const bool present[kNumSpecies]) {
  DerivedConstants c;
  c.integrator = p.numerics.integrator;
  c.wall_friction = p.contact.wall_friction;
  c.rotation = p.contact.rotation;
  c.mu_pp = p.contact.mu_pp;
  c.mu_pw = p.contact.mu_pw;
  c.tangential_mass_factor = c.rotation ? 2.0 / 7.0 : 1.0;
  c.damping_weight = damping_weight(c.integrator);
  c.k_n = p.contact.k_n * p.numerics.stiffness_scale;
  c.k_s = p.contact.k_s_ratio * c.k_n;
  double d_min = std::numeric_limits<double>::infinity();
  for (int s = 0; s < kNumSpecies; ++s) {
    const double d = p.scene.species[s].diameter;
    c.species_present[s] = present[s];
    c.radius[s] = 0.5 * d;
    c.mass[s] = p.scene.species[s].density * sphere_volume_of_diameter(d);
    c.inv_mass[s] = 1.0 / c.mass[s];
    c.inv_inertia[s] = c.rotation ? 1.0 / (0.4 * c.mass[s] * c.radius[s] * c.radius[s]) : 0.0;
    c.gamma_n_pw[s] = normal_damping(c.k_n, c.mass[s], p.contact.restitution_pw);
    c.gamma_s_pw[s] = p.contact.gamma_s_ratio * c.gamma_n_pw[s];
    c.contact_time_pw[s] = contact_time(c.k_n, c.mass[s], p.contact.restitution_pw);
    if (present[s]) d_min = std::min(d_min, d);
  }
  if (!std::isfinite(d_min)) d_min = std::min(p.scene.species[0].diameter, p.scene.species[1].diameter);
  for (int a = 0; a < kNumSpecies; ++a) {
    for (int b = a; b < kNumSpecies; ++b) {
      const int k = a + b;
      const double m_eff = effective_mass(c.mass[a], c.mass[b]);
      c.gamma_n_pp[k] = normal_damping(c.k_n, m_eff, p.contact.restitution_pp);
      c.gamma_s_pp[k] = p.contact.gamma_s_ratio * c.gamma_n_pp[k];
      c.contact_time_pp[k] = contact_time(c.k_n, m_eff, p.contact.restitution_pp);
    }
  }
  if (p.numerics.dt > 0.0) {
    c.dt = p.numerics.dt;
  } else {
    double t_min = std::numeric_limits<double>::infinity();
    for (int a = 0; a < kNumSpecies; ++a) {
      if (!present[a]) continue;
      t_min = std::min(t_min, c.contact_time_pw[a]);
      for (int b = a; b < kNumSpecies; ++b)
        if (present[b]) t_min = std::min(t_min, c.contact_time_pp[a + b]);
    }
    if (!std::isfinite(t_min)) t_min = c.contact_time_pp[0];
    c.dt = t_min / p.numerics.steps_per_contact;
  }
  c.skin = p.numerics.skin > 0.0 ? p.numerics.skin : 0.1 * d_min;
  return c;
}

std::vector<StabilityLimit> stability_limits(const DerivedConstants& c) {
  // The worst case of each limit over the pair kinds / species present. kappa weighs the
  // dissipative forces (docs/physics.md, "Where methods fail"): one damped contact is stable
  // for (omega0 dt)^2 / 4 + kappa zeta omega0 dt < 1, a viscous slip for lambda dt < 2 / kappa.
  // A tangential limit does not apply where mu = 0 (no tangential force): value 0, max_dt inf.
  const double kappa = c.damping_weight;
  const double viscous_limit = 2.0 / kappa;
  const double f = c.tangential_mass_factor;
  const std::string mass = c.rotation ? "(2/7) m" : "m";
  const auto factor = [](double x) { return x == 1.0 ? std::string() : fmt(x) + " "; };  // "" for 1
  StabilityLimit normal{"normal contact (omega0 dt < 2 (sqrt(1 + " + factor(kappa * kappa) + "zeta^2) - " +
                            factor(kappa) + "zeta))",
                        "", 0, 1, 0};
  const double none = std::numeric_limits<double>::infinity();  // max_dt of a limit that does not apply
  StabilityLimit spring{"wall tangential spring (sqrt(k_s / (" + mass + ")) dt < 2)", "", 0, 2, none};
  StabilityLimit wall_viscous{"viscous wall tangential (gamma_s dt / (" + mass + ") < " + fmt(viscous_limit) + ")",
                              "", 0, viscous_limit, none};
  StabilityLimit viscous{"viscous tangential (gamma_s dt / (" + mass + "_eff) < " + fmt(viscous_limit) + ")", "", 0,
                         viscous_limit, none};
  const auto max_dt_of_rate = [&](double rate) {
    return rate > 0 ? viscous_limit / rate : std::numeric_limits<double>::infinity();
  };
  double worst_normal = -1;
  const auto consider_normal = [&](const std::string& who, double m_eff, double gamma_n) {
    const double omega0 = std::sqrt(c.k_n / m_eff);
    const double zeta = gamma_n / (2.0 * std::sqrt(c.k_n * m_eff));
    const double limit = explicit_stability_limit(zeta, kappa);
    const double value = omega0 * c.dt;
    if (value / limit > worst_normal) {
      worst_normal = value / limit;
      normal = {normal.name, who, value, limit, limit / omega0};
    }
  };
  for (int a = 0; a < kNumSpecies; ++a) {
    if (!c.species_present[a]) continue;
    consider_normal(std::string(kSpeciesName[a]) + "-wall", c.mass[a], c.gamma_n_pw[a]);
    const double w = c.mu_pw > 0 ? std::sqrt(c.k_s / (f * c.mass[a])) : 0.0;
    if (w * c.dt > spring.value) spring = {spring.name, kSpeciesName[a], w * c.dt, 2.0, 2.0 / w};
    const double wall_rate = c.mu_pw > 0 ? c.gamma_s_pw[a] / (f * c.mass[a]) : 0.0;
    if (wall_rate * c.dt >= wall_viscous.value)
      wall_viscous = {wall_viscous.name, kSpeciesName[a], wall_rate * c.dt, viscous_limit, max_dt_of_rate(wall_rate)};
    for (int b = a; b < kNumSpecies; ++b) {
      if (!c.species_present[b]) continue;
      const int k = a + b;
      const double m_eff = effective_mass(c.mass[a], c.mass[b]);
      consider_normal(kPairName[k], m_eff, c.gamma_n_pp[k]);
      const double rate = c.mu_pp > 0 ? c.gamma_s_pp[k] / (f * m_eff) : 0.0;
      if (rate * c.dt >= viscous.value)
        viscous = {viscous.name, kPairName[k], rate * c.dt, viscous_limit, max_dt_of_rate(rate)};
    }
  }
  return {normal, c.wall_friction == WallFriction::spring ? spring : wall_viscous, viscous};
}

double kinetic_energy(const SimulationState& s, const DerivedConstants& c) {
  if (s.size() == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int sp = s.species[i];
    sum += 0.5 * c.mass[sp] * s.velocity[i].squaredNorm();
    if (c.rotation) sum += 0.5 / c.inv_inertia[sp] * s.omega[i].squaredNorm();
  }
  return sum / static_cast<double>(s.size());
}

static int thread_count(const SimulationParams& p) {
  return p.numerics.threads > 0 ? p.numerics.threads : omp_get_max_threads();
}

Simulation::~Simulation() = default;
Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;

Simulation::Simulation(SimulationState state) : state_(std::move(state)) {
  validate(state_.params);
  const std::size_t n = state_.size();
  if (state_.species.size() != n || state_.radius.size() != n || state_.position.size() != n ||
      state_.velocity.size() != n || state_.omega.size() != n)
    throw std::invalid_argument("SimulationState: per-particle arrays differ in length");
  bool present[kNumSpecies] = {false, false};
  for (uint8_t sp : state_.species) {
    if (sp >= kNumSpecies) throw std::invalid_argument("SimulationState: species index out of range");
    present[sp] = true;
  }
  c_ = derive_constants(state_.params, present);
  kernel_ = &detail::select_pair_kernel();
  team_ = std::make_unique<Team>();
  team_->set_team(thread_count(state_.params));

  const std::vector<StabilityLimit> limits = stability_limits(c_);
  double max_stable_dt = std::numeric_limits<double>::infinity();
  for (const StabilityLimit& lim : limits) max_stable_dt = std::min(max_stable_dt, lim.max_dt);
  for (const StabilityLimit& lim : limits) {
    if (lim.value < lim.limit) continue;
    const std::string msg = "time step dt = " + fmt(c_.dt) + " s violates the " + lim.name + " limit for " +
                            lim.pair + " (" + integrator_name(c_.integrator) + "): value " + fmt(lim.value) +
                            " >= " + fmt(lim.limit) + "; the largest stable dt is " + fmt(max_stable_dt) + " s";
    if (!state_.params.numerics.allow_unstable_dt)
      throw std::invalid_argument(msg + " (set numerics.allow_unstable_dt to run anyway)");
    warnings_.push_back("warning: " + msg + " (running anyway: numerics.allow_unstable_dt)");
  }

  for (std::size_t i = 0; i < n; ++i)
    if (state_.radius[i] != c_.radius[state_.species[i]])
      throw std::invalid_argument("SimulationState: particle id " + std::to_string(state_.id[i]) + " has radius " +
                                  fmt(state_.radius[i]) + " m, but its species' diameter gives " +
                                  fmt(c_.radius[state_.species[i]]) + " m");
  for (auto& w : state_.wall_spring)
    if (w.size() != n) w.assign(n, Vec3::Zero());
  // Without rotation the angular velocities are zero (a state from elsewhere may carry some).
  if (!c_.rotation)
    for (Vec3& w : state_.omega) w.setZero();
  // The viscous wall law keeps no history.
  if (c_.wall_friction == WallFriction::viscous)
    for (auto& w : state_.wall_spring)
      for (Vec3& h : w) h.setZero();
  if (keeps_half_step(c_.integrator)) {
    half_velocity_.assign(n, Vec3::Zero());
    half_omega_.assign(n, Vec3::Zero());
  }
  wall_mask_.assign(n, 0);
  static constexpr double kZero[3] = {0.0, 0.0, 0.0};
  for (std::size_t i = 0; i < n; ++i)
    for (int surface = 0; surface < kNumWallSurfaces; ++surface)
      if (std::memcmp(state_.wall_spring[surface][i].data(), kZero, sizeof kZero) != 0)  // -0.0 counts as set
        wall_mask_[i] |= static_cast<uint8_t>(1u << surface);

  if (state_.force.size() != n || state_.torque.size() != n || state_.reference_position.size() != n) {
    // Fresh state: sort, build the list, and evaluate the forces of the resting drum.
    state_.force.assign(n, Vec3::Zero());
    state_.torque.assign(n, Vec3::Zero());
    rebuild_neighbors(/*resort=*/true);
    advance(1, 0.0, Mode::forces_only, /*drifted=*/true);
  } else {
    rebuild_neighbors(/*resort=*/false);
  }
}

const char* Simulation::simd_kernel() const { return kernel_->name; }

void Simulation::rebuild_neighbors(bool resort) {
  const double t0 = omp_get_wtime();
  const double r_max = std::max(c_.species_present[kLarge] ? c_.radius[kLarge] : 0.0,
                                c_.species_present[kSmall] ? c_.radius[kSmall] : 0.0);
  const CellGrid grid = make_grid(state_.params.drum.radius, state_.params.drum.length, 2.0 * r_max + c_.skin);
  const std::size_t n = state_.size();
  if (resort) {
    const std::vector<int32_t> order = cell_order(grid, state_.position);
    const int nt = thread_count(state_.params);
    const auto permute = [&](auto& v) {
      std::remove_reference_t<decltype(v)> out(n);
#pragma omp parallel for schedule(static) num_threads(nt)
      for (std::size_t k = 0; k < n; ++k) out[k] = v[order[k]];
      v.swap(out);
    };
    permute(state_.id);
    permute(state_.species);
    permute(state_.radius);
    permute(state_.position);
    permute(state_.velocity);
    permute(state_.omega);
    permute(state_.force);
    permute(state_.torque);
    for (auto& w : state_.wall_spring) permute(w);
    permute(wall_mask_);
    if (!half_velocity_.empty()) {  // a rebuild between the opening kick and the forces
      permute(half_velocity_);
      permute(half_omega_);
    }
    state_.reference_position = state_.position;
    ++state_.neighbor_builds;
  }
  build_neighbor_list(grid, state_.reference_position, state_.radius, c_.skin, thread_count(state_.params), list_);
  // Work estimate per particle, in units of one list slot: its row's slots (distance tests
  // and contacts) plus walls, gravity and the update. The measured shares correct the rest.
  constexpr int64_t kParticleWork = 4;
  std::vector<int64_t> work_prefix(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    work_prefix[i + 1] = work_prefix[i] + kParticleWork + (list_.row_start[i + 1] - list_.row_start[i]);
  // reach[i]: the largest partner index of rows 0 .. i (-1 if none).
  std::vector<int32_t> reach(n);
  int32_t largest = -1;
  for (std::size_t i = 0; i < n; ++i) {
    for (int32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) largest = std::max(largest, list_.partner[k]);
    reach[i] = largest;
  }
  team_->set_rows(std::move(work_prefix), std::move(reach));
  const std::size_t slots = list_.slots();
  slot_kind_.resize(slots);
#pragma omp parallel for schedule(static) num_threads(thread_count(state_.params))
  for (std::size_t k = 0; k < slots; ++k)
    slot_kind_[k] = static_cast<uint8_t>(state_.species[list_.row_of[k]] + state_.species[list_.partner[k]]);
  team_->publish_shadow_all(shadow_sources());
  timings_.rebuild += omp_get_wtime() - t0;
}

std::array<const double*, 3> Simulation::shadow_sources() const {
  return {state_.position.data()->data(), state_.velocity.data()->data(), state_.omega.data()->data()};
}

void Simulation::reset_clock() {
  state_.step = 0;
  state_.time = 0.0;
  state_.drum_angle = 0.0;
}

// Pass 2 of a step (advance) for particles [first, last): walls, gravity and the integrator's
// update, on plain doubles with the constants in locals, so that nothing round-trips through
// a stack copy of a vector (a partial store followed by a wide load stalls the pipeline).
// The operations and their order are those of the vector formulas in the comments.
// run<Integ, kViscousWall>: Integ, the integrator's policy (integrators.h; with
// half_step_arrays the velocity arrays hold what the forces see and the half-step velocities are
// in u, wu); kViscousWall, the viscous wall law instead of the spring. Compile-time, so that
// velocity Verlet with the spring runs the code it always ran.
struct ParticlePass {
  using Update = Simulation::Update;
  double *x, *v, *w, *force, *torque;
  const double *u, *wu;  // the half-step velocities of an integrator with half_step_arrays (else unused)
  const double* xref;
  double* spring[kNumWallSurfaces];
  const double* radius;
  const uint8_t* species;
  uint8_t* wall_mask;
  const DerivedConstants* c;
  double k_n, k_s, dt, kick, mu_pw, R, half_length, g, wall_omega;
  double torque_scale;  // 1, or 0 without rotation (no torques)
  bool clip, divider;
  Update update;

  struct Totals {
    int64_t wall_contacts = 0;
    double max_ratio = 0.0, nonfinite_probe = 0.0;
  };

  // Wall contact. `nrm` points from the wall into the particle; `p` is the contact point on
  // the wall surface. The normal dashpot (and the viscous wall law) see the velocities xv, wv
  // (v*, w* under predictor Verlet); the spring integrates the slip of the half-step velocities
  // xu, wu (the midpoint rule, as velocity Verlet does with xu = xv).
  template <class Integ, bool kViscousWall>
  __attribute__((always_inline)) inline void wall(int surface, int i, double overlap, const double nrm[3],
                                                  const double p[3], const double xv[3], const double wv[3],
                                                  const double xu[3], const double wuv[3], double ri,
                                                  double gamma_n, double gamma_s, double f[3], double cr[3],
                                                  Totals& tot) const {
    ++tot.wall_contacts;
    tot.max_ratio = std::max(tot.max_ratio, overlap / ri);
    // wall velocity Omega x p; rel_v = v - r (w x n) - wall_v
    const double wall_v[3] = {-wall_omega * p[1], wall_omega * p[0], 0.0};
    const auto relative = [&](const double vel[3], const double spin[3], double rel[3]) {
      const double wxn[3] = {spin[1] * nrm[2] - spin[2] * nrm[1], spin[2] * nrm[0] - spin[0] * nrm[2],
                             spin[0] * nrm[1] - spin[1] * nrm[0]};
      for (int k = 0; k < 3; ++k) rel[k] = (vel[k] - ri * wxn[k]) - wall_v[k];
    };
    double rel[3];
    relative(xv, wv, rel);
    const double normal_speed = (rel[0] * nrm[0] + rel[1] * nrm[1]) + rel[2] * nrm[2];
    const double f_n = LinearSpringDashpot::normal_force(k_n, gamma_n, overlap, normal_speed, clip);
    double f_t[3];
    if constexpr (kViscousWall) {
      ViscousCoulomb::force(gamma_s, mu_pw, f_n, rel, normal_speed, nrm, f_t);  // the pairs' law on the wall
    } else {
      // Static-friction spring (seed eq. for F_s^pw).
      double* hist = spring[surface] + 3 * i;
      double slip[3];
      if constexpr (Integ::half_step_arrays) {
        double rel_u[3];
        relative(xu, wuv, rel_u);
        const double speed_u = (rel_u[0] * nrm[0] + rel_u[1] * nrm[1]) + rel_u[2] * nrm[2];
        for (int k = 0; k < 3; ++k) slip[k] = rel_u[k] - speed_u * nrm[k];
      } else {
        for (int k = 0; k < 3; ++k) slip[k] = rel[k] - normal_speed * nrm[k];
      }
      SpringCoulomb::force(k_s, mu_pw, f_n, slip, nrm, dt, hist, f_t);
    }
    for (int k = 0; k < 3; ++k) f[k] += f_n * nrm[k] + f_t[k];
    cr[0] += nrm[1] * f_t[2] - nrm[2] * f_t[1];  // n x F_t
    cr[1] += nrm[2] * f_t[0] - nrm[0] * f_t[2];
    cr[2] += nrm[0] * f_t[1] - nrm[1] * f_t[0];
  }

  template <class Integ, bool kViscousWall>
  void run(int first, int last, Totals& tot) const {
    const double reach_of[kNumSpecies] = {R - c->radius[0], R - c->radius[1]};
    for (int i = first; i < last; ++i) {
      double f[3] = {force[3 * i], force[3 * i + 1], force[3 * i + 2]};
      double cr[3] = {torque[3 * i], torque[3 * i + 1], torque[3 * i + 2]};
      const double xi[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
      const double vi[3] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
      const double wi[3] = {w[3 * i], w[3 * i + 1], w[3 * i + 2]};
      // Where the closing kick starts and what the wall spring integrates: the half-step
      // velocities (velocity Verlet: the arrays themselves).
      double ui[3], wui[3];
      for (int k = 0; k < 3; ++k) {
        ui[k] = Integ::half_step_arrays ? u[3 * i + k] : vi[k];
        wui[k] = Integ::half_step_arrays ? wu[3 * i + k] : wi[k];
      }
      const double ri = radius[i];
      const int si = species[i];
      const double gamma_n = c->gamma_n_pw[si];
      const double gamma_s = kViscousWall ? c->gamma_s_pw[si] : 0.0;
      uint8_t touching = wall_mask[i];
      const auto no_wall = [&](int surface) {
        if (touching & (1u << surface)) {
          double* hist = spring[surface] + 3 * i;
          hist[0] = hist[1] = hist[2] = 0.0;
          touching &= static_cast<uint8_t>(~(1u << surface));
        }
      };
      // The spring law marks the surfaces whose history may be non-zero; the viscous one has none.
      const auto touch = [&](int surface) {
        if (!kViscousWall) touching |= 1u << surface;
      };
      const double rp_sq = xi[0] * xi[0] + xi[1] * xi[1];
      const double reach = reach_of[si];
      if (rp_sq > reach * reach) {
        const double rp = std::sqrt(rp_sq);
        const double nrm[3] = {-xi[0] / rp, -xi[1] / rp, 0.0};
        const double p[3] = {xi[0] * (R / rp), xi[1] * (R / rp), xi[2]};
        touch(kMantle);
        wall<Integ, kViscousWall>(kMantle, i, ri - (R - rp), nrm, p, vi, wi, ui, wui, ri, gamma_n, gamma_s, f,
                                       cr, tot);
      } else {
        no_wall(kMantle);
      }
      const double low_overlap = ri - (xi[2] + half_length);
      if (low_overlap > 0.0) {
        const double nrm[3] = {0.0, 0.0, 1.0};
        const double p[3] = {xi[0], xi[1], -half_length};
        touch(kCapLow);
        wall<Integ, kViscousWall>(kCapLow, i, low_overlap, nrm, p, vi, wi, ui, wui, ri, gamma_n, gamma_s, f, cr,
                                       tot);
      } else {
        no_wall(kCapLow);
      }
      const double high_overlap = ri - (half_length - xi[2]);
      if (high_overlap > 0.0) {
        const double nrm[3] = {0.0, 0.0, -1.0};
        const double p[3] = {xi[0], xi[1], half_length};
        touch(kCapHigh);
        wall<Integ, kViscousWall>(kCapHigh, i, high_overlap, nrm, p, vi, wi, ui, wui, ri, gamma_n, gamma_s, f,
                                       cr, tot);
      } else {
        no_wall(kCapHigh);
      }
      wall_mask[i] = touching;
      if (divider) {
        const double side = si == kSmall ? -1.0 : 1.0;  // small particles live in z < 0
        const double overlap = ri - side * xi[2];
        if (overlap > 0.0) {
          tot.max_ratio = std::max(tot.max_ratio, overlap / ri);
          const double normal_speed = side * vi[2];
          f[2] += side * LinearSpringDashpot::normal_force(k_n, gamma_n, overlap, normal_speed, clip);
        }
      }
      f[1] -= c->mass[si] * g;
      const double t[3] = {(-ri * cr[0]) * torque_scale, (-ri * cr[1]) * torque_scale, (-ri * cr[2]) * torque_scale};
      for (int k = 0; k < 3; ++k) {
        force[3 * i + k] = f[k];
        torque[3 * i + k] = t[k];
      }
      // The probe's six values: f and t, or the updated velocities.
      double pa[3] = {f[0], f[1], f[2]}, pb[3] = {t[0], t[1], t[2]};
      if (update != Update::none) {
        const double sv = kick * c->inv_mass[si], sw = kick * c->inv_inertia[si];
        for (int k = 0; k < 3; ++k) {
          pa[k] = v[3 * i + k] = ui[k] + sv * f[k];
          pb[k] = w[3 * i + k] = wui[k] + sw * t[k];
        }
      }
      // A non-finite force or torque makes the updated velocities non-finite, and a non-finite
      // position the next force, so this catches every blow-up within a step. x * 0 is 0 for
      // finite x and NaN otherwise: the probe sums to exactly 0 unless something is not finite.
      tot.nonfinite_probe += (((pa[0] + pa[1]) + (pa[2] + pb[0])) + (pb[1] + pb[2])) * 0.0;
    }
  }

  // The instantiation for the constants' integrator and wall law (forces only: as velocity
  // Verlet, the arrays hold the velocities the forces are evaluated at).
  void run_for(int first, int last, Totals& tot) const {
    const Integrator integrator = update == Update::none ? Integrator::velocity_verlet : c->integrator;
    const bool viscous = c->wall_friction == WallFriction::viscous;
    with_integrator(integrator, [&](auto policy) {
      using Integ = decltype(policy);
      viscous ? run<Integ, true>(first, last, tot) : run<Integ, false>(first, last, tot);
    });
  }
};

namespace {

// The opening kick and drift of particles [first, last), on plain doubles (kick_v, kick_w:
// dt/2 / m and dt/2 / I per species): the policy's open() for each component (integrators.h; u,
// wu are the half-step arrays of a policy with half_step_arrays, else null). Returns the largest
// squared displacement from xref, (d0^2 + d1^2) + d2^2 (NaN compares false: a non-finite
// position does not count here; the forces it gives are caught as non-finite).
template <class Integ>
double open_rows(int first, int last, double* __restrict x, double* __restrict v, double* __restrict w,
                 double* __restrict u, double* __restrict wu, const double* __restrict f,
                 const double* __restrict t, const double* __restrict xref, const uint8_t* __restrict species,
                 const double kick_v[kNumSpecies], const double kick_w[kNumSpecies], double dt) {
  const double kv[kNumSpecies] = {kick_v[0], kick_v[1]}, kw[kNumSpecies] = {kick_w[0], kick_w[1]};
  double md = 0.0;
  for (int i = first; i < last; ++i) {
    const int si = species[i];
    const double sv = kv[si], sw = kw[si];
    double d[3];
    for (int k = 0; k < 3; ++k) {
      const std::size_t q = 3 * static_cast<std::size_t>(i) + k;
      Integ::open(q, x, v, w, u, wu, f, t, sv, sw, dt);
      d[k] = x[q] - xref[q];
    }
    md = std::max(md, (d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]);
  }
  return md;
}

}  // namespace

namespace detail {

// Maxima, sums of counts, and the probe (0 or NaN): the same whatever the order.
void StepReport::add(const StepReport& o) {
  max_disp_sq = std::max(max_disp_sq, o.max_disp_sq);
  max_ratio = std::max(max_ratio, o.max_ratio);
  probe += o.probe;
  pair_contacts += o.pair_contacts;
  wall_contacts += o.wall_contacts;
}

}  // namespace detail

namespace {

// The passes of one DEM step, as the block scheduler runs them (block_scheduler.h) for each
// thread's block: the integrator's opening kick and drift; the pair pass (distance tests of the
// rows before the boundary while the scheduler prefetches; the boundary rows' contacts, whose
// forces on later threads' particles are handed over; the rest of the block's; the earlier
// threads' hand-overs); the decision on the team's report; pass 2 (walls, gravity, closing kick).
// Every sum takes its contacts in decreasing slot order: the boundary rows' first, then the rest
// of the block's, then those of earlier threads' rows (smaller slots), whatever the split. Every
// particle's arithmetic is that of a single thread, in the same order.
struct StepPasses {
  using Report = detail::StepReport;
  using Scratch = detail::PairScratch;
  const detail::PairKernel* kernel;
  detail::PairKernelArgs args, boundary_args;  // boundary_args reads partners from the shadows
  std::vector<Scratch>* scratch;
  const int32_t *row_start, *partner;
  Vec3 *fw, *tw;
  ParticlePass pp;
  // The opening kick and drift.
  Integrator integrator;
  double *x, *v, *w, *half_v, *half_w;
  const double *xref;
  const uint8_t* species;
  double kick_v[kNumSpecies], kick_w[kNumSpecies], dt;
  // The decision.
  bool moves;
  double half_skin_sq, blowup_ratio;
  // Thread 0's books: contacts of the completed steps, the last one's report, why it stopped.
  int64_t contacts_sum = 0;
  Report latest;
  enum class Why { none, rebuild, blowup } why = Why::none;

  Scratch& mine(const detail::Block& b) { return (*scratch)[b.t]; }

  void open(const detail::Block& b, Report& r) {
    r.max_disp_sq = with_integrator(integrator, [&](auto policy) {
      return open_rows<decltype(policy)>(b.first, b.last, x, v, w, half_v, half_w, fw->data(), tw->data(), xref,
                                         species, kick_v, kick_w, dt);
    });
  }

  std::size_t begin(const detail::Block& b) {
    Scratch& m = mine(b);
    const auto room = static_cast<std::size_t>(row_start[b.last] - row_start[b.first]);
    if (m.touching.size() < room) m.touching.resize(room);
    m.n_rest = m.n_boundary = 0;
    for (int i = b.first; i < b.last; ++i) {
      fw[i].setZero();
      tw[i].setZero();
    }
    return room;
  }

  // The distance tests of the rows before the boundary need only this block's particles.
  void interior(const detail::Block& b, int chunk, int chunks) {
    Scratch& m = mine(b);
    const int64_t s0 = row_start[b.first], s1 = row_start[b.boundary];
    m.n_rest += kernel->find_touching(args, s0 + (s1 - s0) * chunk / chunks, s0 + (s1 - s0) * (chunk + 1) / chunks,
                                      m.touching.data() + m.n_rest);
  }

  void boundary(const detail::Block& b, Report& r, detail::HandOver& out) {
    Scratch& m = mine(b);
    const detail::PairKernelArgs& a = b.shadowed ? boundary_args : args;
    int32_t* touching = m.touching.data() + (row_start[b.boundary] - row_start[b.first]);
    detail::ForeignContacts handed{out.slot.data(), out.value.data(), 0};
    m.n_boundary = kernel->find_touching(a, row_start[b.boundary], row_start[b.last], touching);
    std::reverse(touching, touching + m.n_boundary);
    r.max_ratio = kernel->contacts(a, touching, m.n_boundary, b.partner_end, &handed);
    out.count = handed.count;
  }

  void rest(const detail::Block& b, Report& r, detail::HandOver& out) {
    Scratch& m = mine(b);
    int32_t* touching = m.touching.data();
    std::reverse(touching, touching + m.n_rest);
    detail::ForeignContacts handed{out.slot.data(), out.value.data(), out.count};
    r.max_ratio = std::max(r.max_ratio, kernel->contacts(args, touching, m.n_rest, b.partner_end, &handed));
    r.pair_contacts = m.n_boundary + m.n_rest;
  }

  // Earlier threads' contacts with this block's particles, in decreasing slot order.
  void receive(const detail::Block& b, const detail::HandOver& in) {
    static_assert(detail::kHandOverWidth == 6);  // the force on the row particle, n x F_t
    for (int64_t q = 0; q < in.count; ++q) {
      const int j = partner[in.slot[q]];
      if (j < b.first || j >= b.last) continue;
      const double* val = &in.value[6 * q];
      fw[j] -= Vec3(val[0], val[1], val[2]);
      tw[j] += Vec3(val[3], val[4], val[5]);
    }
  }

  // A blow-up in the step before (a non-finite value, an overlap past the limit) stops the
  // region, and so does a displacement past half the skin (the list must be rebuilt first).
  bool decide(const detail::Block& b, const Report& before) {
    if (b.step > 0) {
      if (b.t == 0) {
        contacts_sum += before.pair_contacts;
        latest = before;
      }
      if (!(before.probe == 0.0) || before.max_ratio > blowup_ratio) {
        if (b.t == 0) why = Why::blowup;
        return false;
      }
    }
    if (moves && !(before.max_disp_sq <= half_skin_sq)) {
      if (b.t == 0) why = Why::rebuild;
      return false;
    }
    return true;
  }

  // Pass 2: the block's contact sums are complete (no other thread adds to them now).
  void finish(const detail::Block& b, Report& r) {
    ParticlePass::Totals tot;
    pp.run_for(b.first, b.last, tot);
    r.max_ratio = std::max(r.max_ratio, tot.max_ratio);
    r.wall_contacts = tot.wall_contacts;
    r.probe = tot.nonfinite_probe;
    r.max_disp_sq = 0.0;  // the block moves only in open(), which reports its displacement
  }
};

}  // namespace

// Steps of one parallel region: the DEM's passes (StepPasses) on the block scheduler. A stop for
// a blow-up in step k is decided in step k + 1, after the threads have moved their particles once
// more: run() then repeats the steps from its rewind point one at a time, which stops exactly
// after step k. The pair pass before a decision writes only the force sums, which the particle
// pass of a step rewrites, so it is simply repeated after a rebuild.
Simulation::Outcome Simulation::advance(int64_t m, double wall_omega, Mode mode, bool drifted) {
  SimulationState& s = state_;
  const int nt = thread_count(s.params);
  const ContactParams& cp = s.params.contact;
  const double k_n = c_.k_n, k_s = c_.k_s, dt = c_.dt, h = 0.5 * c_.dt;
  const bool clip = cp.clip_attraction;
  const Update update = mode == Mode::forces_only ? Update::none : Update::half_kick;
  const bool half_step = keeps_half_step(c_.integrator);

  Vec3* x = s.position.data();
  Vec3* v = s.velocity.data();
  Vec3* w = s.omega.data();
  const Vec3* xref = s.reference_position.data();
  Vec3* fw = s.force.data();   // pass 1 leaves the contact sums here, pass 2 the totals
  Vec3* tw = s.torque.data();  // pass 1: sum of n x F_t over the contacts; pass 2: the torque

  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  StepPasses passes;
  detail::PairKernelArgs& args = passes.args;
  args.x = x->data();
  args.v = v->data();
  args.w = w->data();
  args.radius = s.radius.data();
  args.xj = args.x;
  args.vj = args.v;
  args.wj = args.w;
  args.row_of = list_.row_of.data();
  args.partner = list_.partner.data();
  args.kind = slot_kind_.data();
  args.force = fw->data();
  args.cross = tw->data();
  for (int a = 0; a < kNumSpecies; ++a)
    for (int b = a; b < kNumSpecies; ++b) {
      const double r_sum = c_.radius[a] + c_.radius[b];
      args.contact_distance[a + b] = r_sum;
      args.contact_distance_sq[a + b] = r_sum * r_sum;
      args.inv_min_radius[a + b] = 1.0 / std::min(c_.radius[a], c_.radius[b]);
      args.law.gamma_n[a + b] = c_.gamma_n_pp[a + b];
      args.law.gamma_s[a + b] = c_.gamma_s_pp[a + b];
    }
  args.law.k_n = k_n;
  args.law.mu = cp.mu_pp;
  args.law.clip = clip;
  // The boundary rows read their partners from the shadow copies, so that no thread reads the
  // cache lines of particles another thread is about to update.
  passes.boundary_args = args;
  passes.boundary_args.xj = team_->shadow(0);
  passes.boundary_args.vj = team_->shadow(1);
  passes.boundary_args.wj = team_->shadow(2);
  passes.kernel = kernel_;
  if (scratch_.size() < static_cast<std::size_t>(nt)) scratch_.resize(nt);
  passes.scratch = &scratch_;
  passes.row_start = list_.row_start.data();
  passes.partner = list_.partner.data();
  passes.fw = fw;
  passes.tw = tw;

  ParticlePass& pp = passes.pp;
  pp.x = x->data();
  pp.v = v->data();
  pp.w = w->data();
  pp.xref = xref->data();
  pp.force = fw->data();
  pp.torque = tw->data();
  for (int surface = 0; surface < kNumWallSurfaces; ++surface) pp.spring[surface] = s.wall_spring[surface].data()->data();
  pp.radius = s.radius.data();
  pp.species = s.species.data();
  pp.wall_mask = wall_mask_.data();
  pp.c = &c_;
  pp.k_n = k_n;
  pp.k_s = k_s;
  pp.dt = dt;
  pp.kick = h;
  double* half_v = half_step ? half_velocity_.data()->data() : nullptr;
  double* half_w = half_step ? half_omega_.data()->data() : nullptr;
  pp.u = half_v;
  pp.wu = half_w;
  pp.torque_scale = c_.rotation ? 1.0 : 0.0;
  pp.mu_pw = cp.mu_pw;
  pp.clip = clip;
  pp.R = s.params.drum.radius;
  pp.half_length = 0.5 * s.params.drum.length;
  pp.g = s.params.drum.gravity;
  pp.wall_omega = wall_omega;
  pp.divider = divider_;
  pp.update = update;

  passes.integrator = c_.integrator;
  passes.x = x->data();
  passes.v = v->data();
  passes.w = w->data();
  passes.half_v = half_v;
  passes.half_w = half_w;
  passes.xref = xref->data();
  passes.species = s.species.data();
  for (int a = 0; a < kNumSpecies; ++a) {  // the opening kick per species
    passes.kick_v[a] = h * c_.inv_mass[a];
    passes.kick_w[a] = h * c_.inv_inertia[a];
  }
  passes.dt = dt;
  passes.moves = mode != Mode::forces_only;
  passes.half_skin_sq = 0.25 * c_.skin * c_.skin;
  passes.blowup_ratio = s.params.numerics.blowup_overlap_fraction;

  const double t_region = omp_get_wtime();
  const auto res = team_->run(m, nt, /*open_first=*/mode == Mode::steps && !drifted, passes.moves, passes,
                              shadow_sources());
  Outcome::Stop stop = Outcome::Stop::done;
  if (res.stop == Team::Stop::done) {
    passes.contacts_sum += res.final.pair_contacts;
    passes.latest = res.final;
  } else {
    stop = passes.why == StepPasses::Why::blowup ? Outcome::Stop::blowup : Outcome::Stop::rebuild;
  }
  const int64_t completed = res.completed;
  const double region = omp_get_wtime() - t_region;
  timings_.integrate += res.open_seconds;
  timings_.pairs += res.pair_seconds;
  timings_.gather += region - res.open_seconds - res.pair_seconds;
  const detail::StepReport& latest = passes.latest;
  if (completed > 0 || mode == Mode::forces_only) {  // else the last step is an earlier region's
    stats_.pair_contacts = latest.pair_contacts;
    stats_.wall_contacts = latest.wall_contacts;
    stats_.max_overlap_ratio = latest.max_ratio;
    max_ratio_ = latest.max_ratio;
    bad_value_ = !(latest.probe == 0.0);
  }
  if (mode != Mode::forces_only) stats_.pair_contacts_total += passes.contacts_sum;
  return {completed, stop};
}

void Simulation::count_steps(int64_t k, bool omega_on) {
  SimulationState& s = state_;
  s.step += k;
  s.time = static_cast<double>(s.step) * c_.dt;
  if (omega_on) s.drum_angle = s.params.drum.omega * s.time;
}

void Simulation::step(bool omega_on) { run(1, omega_on); }

void Simulation::set_threads(int threads) {
  if (threads < 0) throw std::invalid_argument("Simulation::set_threads: threads = " + std::to_string(threads) +
                                               ": must be >= 0 (0 = OpenMP default)");
  state_.params.numerics.threads = threads;
  const int nt = thread_count(state_.params);
  if (team_->team() == nt) return;
  // A team of a size seen before takes up the split it had measured, a new one an even split;
  // either writes its shadow copies afresh.
  team_->set_team(nt);
  team_->publish_shadow_all(shadow_sources());
}

void Simulation::run(int64_t n, bool omega_on) { run_steps(n, omega_on, /*lagged=*/true, /*drifted=*/false); }

// `lagged`: several steps per parallel region, with a rewind point to repeat them from should one
// blow up (advance() decides that a step later); otherwise one step per region. `drifted`:
// the opening kick and drift of the first step are done.
void Simulation::run_steps(int64_t n, bool omega_on, bool lagged, bool drifted) {
  SimulationState& s = state_;
  const double wall_omega = omega_on ? s.params.drum.omega : 0.0;
  while (n > 0) {
    const int64_t m = lagged ? n : 1;
    if (m > 1) {
      rewind_point(/*save=*/true);
      rewind_.drifted = drifted;
    }
    const Outcome o = advance(m, wall_omega, Mode::steps, drifted);
    count_steps(o.steps, omega_on);
    n -= o.steps;
    drifted = false;
    if (o.stop == Outcome::Stop::rebuild) {
      rebuild_neighbors(/*resort=*/true);
      drifted = true;
    } else if (o.stop == Outcome::Stop::blowup) {
      // Repeat the region's steps one at a time from the rewind point: they stop after the step
      // that blew up, with the state as it was then.
      rewind_point(/*save=*/false);
      run_steps(o.steps, omega_on, /*lagged=*/false, rewind_.drifted);
      throw std::logic_error("Simulation: repeating the steps before a blow-up did not reproduce it");
    } else if (bad_value_ || max_ratio_ > s.params.numerics.blowup_overlap_fraction) {
      report_blowup();
    }
  }
}

// Copies the particle arrays and counters to the rewind point (save) or back. The particle order
// and the list are those of the rewind point: a region ends at a rebuild.
void Simulation::rewind_point(bool save) {
  SimulationState& s = state_;
  const auto copy = [save](auto& live, auto& kept) {
    if (save) {
      kept = live;
    } else {
      live = kept;
    }
  };
  copy(s.position, rewind_.position);
  copy(s.velocity, rewind_.velocity);
  copy(s.omega, rewind_.omega);
  copy(s.force, rewind_.force);
  copy(s.torque, rewind_.torque);
  copy(s.wall_spring, rewind_.wall_spring);
  copy(wall_mask_, rewind_.wall_mask);
  copy(half_velocity_, rewind_.half_velocity);
  copy(half_omega_, rewind_.half_omega);
  copy(s.step, rewind_.step);
  copy(s.time, rewind_.time);
  copy(s.drum_angle, rewind_.drum_angle);
  if (!save) team_->publish_shadow_all(shadow_sources());
}

void Simulation::report_blowup() const {
  const SimulationState& s = state_;
  const double limit = s.params.numerics.blowup_overlap_fraction;
  const double R = s.params.drum.radius, half_length = 0.5 * s.params.drum.length;
  std::ostringstream msg;
  msg << "simulation blew up at step " << s.step << " (t = " << fmt(s.time) << " s): ";
  const auto who = [&](std::size_t i) {
    return "particle id " + std::to_string(s.id[i]) + " (" + kSpeciesName[s.species[i]] + ")";
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto finite = [](const Vec3& a) { return std::isfinite(a.sum()); };
    const char* what = !finite(s.position[i]) ? "position" : !finite(s.velocity[i]) ? "velocity"
                       : !finite(s.omega[i])  ? "angular velocity" : !finite(s.force[i]) ? "force"
                       : !finite(s.torque[i]) ? "torque" : nullptr;
    if (what) {
      msg << who(i) << ": " << what << " is not finite";
      throw BlowUpError(msg.str());
    }
  }
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& x = s.position[i];
    const double rp = std::hypot(x.x(), x.y());
    if (rp > R || std::abs(x.z()) > half_length) {
      msg << who(i) << " is outside the drum (r = " << fmt(rp) << " m, z = " << fmt(x.z()) << " m)";
      throw BlowUpError(msg.str());
    }
  }
  // Worst overlap, pairs first, in a fixed order.
  double worst = -1;
  std::string detail;
  for (std::size_t i = 0; i < s.size(); ++i) {
    for (int slot = list_.row_start[i]; slot < list_.row_start[i + 1]; ++slot) {
      const int j = list_.partner[slot];
      const double overlap = s.radius[i] + s.radius[j] - (s.position[i] - s.position[j]).norm();
      const double ratio = overlap / std::min(s.radius[i], s.radius[j]);
      if (ratio > worst) {
        worst = ratio;
        detail = who(i) + " and particle id " + std::to_string(s.id[j]) + ": overlap / smaller radius = " +
                 fmt(ratio);
      }
    }
    const Vec3& x = s.position[i];
    const double ri = s.radius[i];
    const double wall_overlap =
        std::max({ri - (R - std::hypot(x.x(), x.y())), ri - (x.z() + half_length), ri - (half_length - x.z())});
    if (wall_overlap / ri > worst) {
      worst = wall_overlap / ri;
      detail = who(i) + " and the drum wall: overlap / radius = " + fmt(worst);
    }
  }
  msg << detail << " exceeds numerics.blowup_overlap_fraction = " << fmt(limit);
  throw BlowUpError(msg.str());
}

}  // namespace segwave
