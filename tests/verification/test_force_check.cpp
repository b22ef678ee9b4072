// An independent check of one whole step: a dense cluster of spheres of two sizes and
// densities, with random velocities and spins, in a small rotating drum, touching one another,
// the mantle and both end caps, with pre-loaded wall-spring histories (some below the Coulomb
// cap, some beyond it, tilted out of the tangent plane, some on surfaces the sphere does not
// touch). After one step every particle's position, velocity, angular velocity, force, torque
// and wall-spring history is compared with a brute-force O(N^2) evaluation of the model as
// docs/physics.md states it, written here from the formulas (no engine function is called for
// the physics: masses, damping coefficients, contact detection, the contact law, the spring's
// rotation and truncation, the wall velocity and the integrator's kicks are all recomputed).
//
// Covered: both integrators (their force paths differ: velocity Verlet evaluates the
// dissipative forces at the half-step velocity, predictor Verlet at v* = v_n + dt a_n while the
// spring integrates the half-step slip), both wall laws (spring, viscous), rotation on and off,
// clip_attraction on and off, both pair kernels (SSE2, AVX2 where the CPU has it) and one and
// two threads (the hand-over of contacts between threads). The pair tangential law is the
// engine's only one, viscous without history: there is no pair spring history to check.
// gamma_s_ratio = 0.6 and mu_pp != mu_pw so that a coefficient used in the place of another
// shows. Applied to the engine one at a time, each of these made the check fail: r_j written as
// r_i in the contact-point velocity (every case with rotation), gamma_n used for gamma_s (every
// case), end caps that do not turn with the drum (every case), and a wall-spring history not
// kept at its length when turned into the tangent plane (every case with the spring law).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "params.h"
#include "simulation.h"
#include "state.h"

using namespace segwave;

namespace {

// SplitMix64, written out so that the cluster is the same on every platform.
struct Random {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  Vec3 in_cube(double half) { return Vec3(uniform(-half, half), uniform(-half, half), uniform(-half, half)); }
  Vec3 direction() {
    for (;;) {
      const Vec3 d = in_cube(1.0);
      const double n = d.norm();
      if (n > 0.1 && n <= 1.0) return d / n;
    }
  }
  // An overlap between 3e-6 and 3e-2 of `radius`, log-uniform: tiny ones (where the dashpot
  // may pull and the Coulomb cap binds) as well as deep ones.
  double overlap(double radius) { return radius * 3e-2 * std::pow(10.0, -4.0 * uniform()); }
};

constexpr int kSmallCount = 38, kLargeCount = 14;

SimulationParams cluster_params() {
  SimulationParams p;
  p.drum.radius = 0.006;
  p.drum.length = 0.008;
  p.drum.omega = 8.0;  // wall speed at the mantle 0.048 m/s: comparable to the particles'
  p.scene.species[kSmall] = {0.002, 2000.0};
  p.scene.species[kLarge] = {0.003, 1300.0};
  p.contact.gamma_s_ratio = 0.6;
  p.contact.mu_pp = 0.4;
  p.contact.mu_pw = 0.3;
  p.numerics.dt = 2e-6;
  return p;
}

// The step's input: a cluster whose positions after the drift are `target` (so that the
// overlaps drawn are those the forces see), its velocities, spins, the forces of "the step
// before" and the wall springs.
struct Cluster {
  std::vector<uint8_t> species;
  std::vector<Vec3> target, velocity, omega, force, torque;
  std::array<std::vector<Vec3>, kNumWallSurfaces> spring;
};

double radius_of(const SimulationParams& p, int species) { return 0.5 * p.scene.species[species].diameter; }
double mass_of(const SimulationParams& p, int species) {
  const double d = p.scene.species[species].diameter;
  return p.scene.species[species].density * std::numbers::pi / 6.0 * d * d * d;
}

// Wall overlaps of a sphere at x: mantle, low cap, high cap.
std::array<double, 3> wall_overlaps(const SimulationParams& p, const Vec3& x, double r) {
  const double half = 0.5 * p.drum.length;
  return {r - (p.drum.radius - std::hypot(x.x(), x.y())), r - (x.z() + half), r - (half - x.z())};
}

// Random sequential growth (large spheres first): each new sphere touches one or two earlier
// ones, the mantle or a cap at overlaps drawn by Random::overlap, and overlaps nothing else by
// more than 3.5 % of the smaller radius.
Cluster make_cluster(const SimulationParams& p, uint64_t seed) {
  Random rng{seed};
  Cluster c;
  const double R = p.drum.radius, half = 0.5 * p.drum.length;
  int left[2] = {kSmallCount, kLargeCount};
  for (int attempt = 0; attempt < 1000000 && left[0] + left[1] > 0; ++attempt) {
    const int sp = left[kLarge] > 0 ? kLarge : kSmall;  // the large ones first, while there is room
    const double r = radius_of(p, sp);
    Vec3 x;
    const double mode = rng.uniform();
    const auto pick = [&] { return static_cast<std::size_t>(rng.uniform() * static_cast<double>(c.target.size())); };
    if (mode < 0.5 && c.target.size() >= 2) {  // on two earlier spheres at once, if they are close enough
      const std::size_t k = pick(), l = pick();
      const double rk = radius_of(p, c.species[k]), rl = radius_of(p, c.species[l]);
      const double dk = rk + r - rng.overlap(std::min(r, rk)), dl = rl + r - rng.overlap(std::min(r, rl));
      const Vec3 axis = c.target[l] - c.target[k];
      const double d = axis.norm();
      if (k == l || d >= dk + dl || d <= std::abs(dk - dl)) continue;
      const Vec3 e = axis / d, side = e.cross(rng.direction()).normalized();
      const double along = (d * d + dk * dk - dl * dl) / (2.0 * d);  // the circle where both shells meet
      x = c.target[k] + along * e + std::sqrt(dk * dk - along * along) * side;
    } else if (mode < 0.65 && !c.target.empty()) {  // on an earlier sphere
      const std::size_t k = pick();
      const double rk = radius_of(p, c.species[k]);
      x = c.target[k] + (rk + r - rng.overlap(std::min(r, rk))) * rng.direction();
    } else if (mode < 0.8) {  // on the mantle
      const double phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double rho = R - r + rng.overlap(r);
      x = Vec3(rho * std::cos(phi), rho * std::sin(phi), rng.uniform(-half + r, half - r));
    } else {  // on a cap, anywhere up to the mantle, or in the corner on both
      const double phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double rho = rng.uniform() < 0.3 ? R - r + rng.overlap(r) : (R - r) * std::sqrt(rng.uniform());
      const double z = half - r + rng.overlap(r);
      x = Vec3(rho * std::cos(phi), rho * std::sin(phi), rng.uniform() < 0.5 ? -z : z);
    }
    bool ok = std::hypot(x.x(), x.y()) < R - 0.5 * r && std::abs(x.z()) < half - 0.5 * r;
    for (const double o : wall_overlaps(p, x, r)) ok = ok && o < 0.035 * r;
    for (std::size_t k = 0; ok && k < c.target.size(); ++k) {
      const double rk = radius_of(p, c.species[k]);
      ok = rk + r - (x - c.target[k]).norm() < 0.035 * std::min(r, rk);
    }
    if (!ok) continue;
    --left[sp];
    c.species.push_back(static_cast<uint8_t>(sp));
    c.target.push_back(x);
    const double m = mass_of(p, sp);
    c.velocity.push_back(rng.in_cube(0.05));
    c.omega.push_back(rng.in_cube(0.05 / r));  // r |omega| comparable to |v|
    c.force.push_back(rng.in_cube(2e3 * m));     // accelerations of a few hundred g, as in a contact
    c.torque.push_back(rng.in_cube(2e3 * m * r));
  }
  if (left[0] + left[1] > 0)
    throw std::runtime_error("make_cluster: the drum is too full for the cluster: " + std::to_string(left[0]) +
                             " small and " + std::to_string(left[1]) + " large left");
  // Wall springs: on the surfaces the sphere touches, a history of length 1e-8 .. 4e-5 m
  // (k_s |xi| from far below to far above mu_pw |F_n|) tilted up to 60 degrees out of the tangent
  // plane (so that turning it into the plane changes its direction by up to 60 degrees); on a
  // quarter of the others, a stale history that must be cleared.
  const double tilt_max = std::numbers::pi / 3.0;
  for (auto& s : c.spring) s.assign(c.target.size(), Vec3::Zero());
  for (std::size_t i = 0; i < c.target.size(); ++i) {
    const Vec3& x = c.target[i];
    const double r = radius_of(p, c.species[i]);
    const std::array<double, 3> overlaps = wall_overlaps(p, x, r);
    const Vec3 normals[3] = {Vec3(-x.x(), -x.y(), 0.0).normalized(), Vec3(0, 0, 1), Vec3(0, 0, -1)};
    for (int s = 0; s < kNumWallSurfaces; ++s) {
      const double length = 1e-8 * std::pow(4e3, rng.uniform());
      if (overlaps[s] > 0.0) {
        const Vec3 n = normals[s];
        const Vec3 tangent = rng.direction().cross(n).normalized();
        const double tilt = rng.uniform(-tilt_max, tilt_max);
        c.spring[s][i] = length * (std::cos(tilt) * tangent + std::sin(tilt) * n);
      } else if (rng.uniform() < 0.25) {
        c.spring[s][i] = length * rng.direction();
      }
    }
  }
  return c;
}

struct Case {
  Integrator integrator;
  WallFriction wall;
  bool rotation;
  bool clip;
};

std::string name_of(const Case& k);
void PrintTo(const Case& k, std::ostream* os) { *os << name_of(k); }

std::string name_of(const Case& k) {
  return std::string(k.integrator == Integrator::velocity_verlet ? "VelocityVerlet" : "PredictorVerlet") +
         (k.wall == WallFriction::spring ? "Spring" : "ViscousWall") + (k.rotation ? "Rotating" : "NoRotation") +
         (k.clip ? "Clipped" : "Unclipped");
}

SimulationParams params_of(const Case& k, int threads) {
  SimulationParams p = cluster_params();
  p.numerics.integrator = k.integrator;
  p.contact.wall_friction = k.wall;
  p.contact.rotation = k.rotation;
  p.contact.clip_attraction = k.clip;
  p.numerics.threads = threads;
  return p;
}

// ---------------------------------------------------------------------------------------------
// The reference: docs/physics.md, "Contact model", "Walls" and "Time integration", by brute force.
struct Reference {
  std::vector<Vec3> x, v, w, force, torque;
  std::array<std::vector<Vec3>, kNumWallSurfaces> spring;
  // Error scales (see the assertions): per particle, the sum of the magnitudes of the terms
  // that make up its force, and that of each of its wall springs.
  std::vector<double> force_scale, contact_scale;
  std::array<std::vector<double>, kNumWallSurfaces> spring_scale;
  // What the cluster exercises (so that the check cannot pass on an empty case).
  int pairs = 0, unequal_pairs = 0, pairs_below_cap = 0, pairs_at_cap = 0, attraction = 0;
  int wall[kNumWallSurfaces] = {}, corners = 0, springs_below_cap_tilted = 0, springs_at_cap = 0, stale = 0;
  int wall_viscous_below_cap = 0, wall_viscous_at_cap = 0;
};

double damping_ratio_of(double e) {
  const double l = std::log(e);
  return -l / std::sqrt(std::numbers::pi * std::numbers::pi + l * l);
}

// `x1`: the positions after the drift, as the engine computed them (checked separately against
// x0 + dt u): the overlaps are differences of nearly equal numbers, so an ulp of a position is
// a large relative error of a small overlap; evaluating both at the same positions leaves only
// the rounding of the force law itself.
Reference reference_step(const SimulationParams& p, const Cluster& c, const std::vector<Vec3>& x0,
                         const std::vector<Vec3>& x1) {
  const std::size_t n = x0.size();
  const double dt = p.numerics.dt, k_n = p.contact.k_n * p.numerics.stiffness_scale;
  const double k_s = p.contact.k_s_ratio * k_n, g = p.drum.gravity, Omega = p.drum.omega;
  const double R = p.drum.radius, half = 0.5 * p.drum.length;
  const bool rotation = p.contact.rotation, clip = p.contact.clip_attraction;
  const bool predictor = p.numerics.integrator == Integrator::predictor_verlet;
  const bool viscous_wall = p.contact.wall_friction == WallFriction::viscous;
  const double zeta_pp = damping_ratio_of(p.contact.restitution_pp);
  const double zeta_pw = damping_ratio_of(p.contact.restitution_pw);
  std::vector<double> m(n), inertia(n), r(n);
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = mass_of(p, c.species[i]);
    r[i] = radius_of(p, c.species[i]);
    inertia[i] = 0.4 * m[i] * r[i] * r[i];
  }
  Reference ref;
  ref.x = x0;
  ref.v.resize(n);
  ref.w.resize(n);
  // Opening kick (and predictor Verlet's prediction). Without rotation the spins are zero.
  std::vector<Vec3> u(n), wu(n), vf(n), wf(n);  // half-step; what the dissipative forces see
  for (std::size_t i = 0; i < n; ++i) {
    u[i] = c.velocity[i] + (0.5 * dt / m[i]) * c.force[i];
    wu[i] = rotation ? Vec3(c.omega[i] + (0.5 * dt / inertia[i]) * c.torque[i]) : Vec3::Zero();
    ref.x[i] = x0[i] + dt * u[i];
    vf[i] = predictor ? Vec3(u[i] + (0.5 * dt / m[i]) * c.force[i]) : u[i];
    wf[i] = predictor && rotation ? Vec3(wu[i] + (0.5 * dt / inertia[i]) * c.torque[i]) : wu[i];
  }
  ref.force.assign(n, Vec3::Zero());
  ref.torque.assign(n, Vec3::Zero());
  ref.force_scale.assign(n, 0.0);
  ref.contact_scale.assign(n, 0.0);
  const auto speed = [&](std::size_t i) { return vf[i].norm() + r[i] * wf[i].norm(); };
  const auto capped = [](Vec3& f_t, double cap) {
    if (f_t.norm() > cap) {
      f_t *= cap / f_t.norm();
      return true;
    }
    return false;
  };
  // Particle pairs: every pair, O(N^2).
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const Vec3 d = x1[i] - x1[j];
      const double dist = std::sqrt((d.x() * d.x() + d.y() * d.y()) + d.z() * d.z());
      const double overlap = r[i] + r[j] - dist;
      if (overlap <= 0.0) continue;
      const Vec3 nrm = d / dist;  // from j to i
      const double m_eff = m[i] * m[j] / (m[i] + m[j]);
      const double gamma_n = 2.0 * zeta_pp * std::sqrt(k_n * m_eff);
      const double gamma_s = p.contact.gamma_s_ratio * gamma_n;
      const Vec3 rel = vf[i] - vf[j] - (r[i] * wf[i] + r[j] * wf[j]).cross(nrm);
      const double v_n = rel.dot(nrm);
      double f_n = k_n * overlap - gamma_n * v_n;
      ref.attraction += f_n < 0.0;
      if (clip && f_n < 0.0) f_n = 0.0;
      Vec3 f_t = -gamma_s * (rel - v_n * nrm);
      const bool at_cap = capped(f_t, p.contact.mu_pp * std::abs(f_n));
      ++ref.pairs;
      ref.pairs_at_cap += at_cap;
      ref.pairs_below_cap += !at_cap;
      ref.unequal_pairs += c.species[i] != c.species[j];
      const Vec3 f = f_n * nrm + f_t;
      ref.force[i] += f;
      ref.force[j] -= f;
      ref.torque[i] += -r[i] * nrm.cross(f_t);
      ref.torque[j] += -r[j] * nrm.cross(f_t);  // -r_j (-n) x (-F_t)
      const double scale = k_n * overlap + (gamma_n + gamma_s) * (speed(i) + speed(j));
      ref.contact_scale[i] += scale;
      ref.contact_scale[j] += scale;
    }
  }
  // Walls, each a body of infinite mass and radius, rotating at Omega about +z.
  for (int s = 0; s < kNumWallSurfaces; ++s) {
    ref.spring[s].assign(n, Vec3::Zero());
    ref.spring_scale[s].assign(n, 0.0);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = x1[i];
    const double m_i = m[i];
    const double gamma_n = 2.0 * zeta_pw * std::sqrt(k_n * m_i);
    const double gamma_s = p.contact.gamma_s_ratio * gamma_n;
    const double rp = std::sqrt(x.x() * x.x() + x.y() * x.y());
    struct Surface {
      double overlap;
      Vec3 nrm, point;
    } const surfaces[kNumWallSurfaces] = {
        {r[i] - (R - rp), Vec3(-x.x() / rp, -x.y() / rp, 0.0), Vec3(x.x() * (R / rp), x.y() * (R / rp), x.z())},
        {r[i] - (x.z() + half), Vec3(0, 0, 1), Vec3(x.x(), x.y(), -half)},
        {r[i] - (half - x.z()), Vec3(0, 0, -1), Vec3(x.x(), x.y(), half)}};
    int touching = 0;
    for (int s = 0; s < kNumWallSurfaces; ++s) {
      const Surface& w = surfaces[s];
      const Vec3 h0 = viscous_wall ? Vec3(Vec3::Zero()) : c.spring[s][i];  // the viscous law keeps none
      if (w.overlap <= 0.0) {
        ref.stale += h0 != Vec3::Zero();
        continue;  // out of contact: no force, the history is cleared
      }
      ++touching;
      ++ref.wall[s];
      const Vec3 nrm = w.nrm;
      const Vec3 wall_v = Omega * Vec3::UnitZ().cross(w.point);
      const Vec3 rel = vf[i] - r[i] * wf[i].cross(nrm) - wall_v;
      const double v_n = rel.dot(nrm);
      double f_n = k_n * w.overlap - gamma_n * v_n;
      ref.attraction += f_n < 0.0;
      if (clip && f_n < 0.0) f_n = 0.0;
      const double cap = p.contact.mu_pw * std::abs(f_n);
      Vec3 f_t;
      const double wall_speed = wall_v.norm() + speed(i) + (u[i].norm() + r[i] * wu[i].norm());
      double scale = k_n * w.overlap + gamma_n * wall_speed;
      if (viscous_wall) {
        f_t = -gamma_s * (rel - v_n * nrm);
        const bool at_cap = capped(f_t, cap);
        ref.wall_viscous_at_cap += at_cap;
        ref.wall_viscous_below_cap += !at_cap;
        scale += gamma_s * wall_speed;
      } else {
        // The history turned into the tangent plane at its length, plus the slip of the
        // half-step velocities over dt; truncated at the Coulomb limit.
        Vec3 h = h0;
        const Vec3 in_plane = h - h.dot(nrm) * nrm;
        if (in_plane.norm() > 0.0) h = in_plane * (h.norm() / in_plane.norm());
        const Vec3 rel_u = u[i] - r[i] * wu[i].cross(nrm) - wall_v;
        h += dt * (rel_u - rel_u.dot(nrm) * nrm);
        f_t = -k_s * h;
        const bool at_cap = capped(f_t, cap);
        if (at_cap) h = -f_t / k_s;
        ref.springs_at_cap += at_cap;
        ref.springs_below_cap_tilted += !at_cap && std::abs(h0.normalized().dot(nrm)) > 0.2;
        ref.spring[s][i] = h;
        ref.spring_scale[s][i] = h0.norm() + dt * wall_speed + p.contact.mu_pw * scale / k_s;
        scale += k_s * (h0.norm() + dt * wall_speed);
      }
      ref.force[i] += f_n * nrm + f_t;
      ref.torque[i] += -r[i] * nrm.cross(f_t);
      ref.contact_scale[i] += scale;
    }
    ref.corners += touching >= 2;
    ref.force[i].y() -= m_i * g;
    ref.force_scale[i] = m_i * g + ref.contact_scale[i];
    if (!rotation) ref.torque[i].setZero();
    // Closing kick.
    ref.v[i] = u[i] + (0.5 * dt / m_i) * ref.force[i];
    ref.w[i] = rotation ? Vec3(wu[i] + (0.5 * dt / inertia[i]) * ref.torque[i]) : Vec3::Zero();
  }
  return ref;
}

// The state the engine starts from: positions x0 = target - dt u (so that the drift lands on
// the cluster drawn), the forces of "the step before", the springs; a restored state (forces
// and reference positions present), so the constructor evaluates nothing and keeps the order.
SimulationState initial_state(const SimulationParams& p, const Cluster& c) {
  SimulationState s;
  s.params = p;
  const double dt = p.numerics.dt;
  for (std::size_t i = 0; i < c.target.size(); ++i) {
    const int sp = c.species[i];
    const Vec3 u = c.velocity[i] + (0.5 * dt / mass_of(p, sp)) * c.force[i];
    s.id.push_back(static_cast<int32_t>(i));
    s.species.push_back(c.species[i]);
    s.radius.push_back(radius_of(p, sp));
    s.position.push_back(c.target[i] - dt * u);
    s.velocity.push_back(c.velocity[i]);
    s.omega.push_back(c.omega[i]);
    s.force.push_back(c.force[i]);
    s.torque.push_back(c.torque[i]);
  }
  s.wall_spring = c.spring;
  s.reference_position = s.position;
  return s;
}

class OneStepForceCheck : public ::testing::TestWithParam<Case> {};

// Tolerance 1e-13 of each quantity's scale: the sum of the magnitudes of the terms it is made
// of (per contact k_n delta + (gamma_n + gamma_s) x the speeds at the contact, plus k_s |xi|;
// per particle the sum over its contacts plus m g; for a velocity |v_n| + dt/2 (|F_old| + the
// force scale) / m). The engine and the reference evaluate the same formulas in another order
// and with coefficients (gamma_n, 1/m, n) that differ in the last bits, so they differ by
// rounding alone: some tens of operations per contact at 1.1e-16 each, summed over a handful
// of contacts, bound it by a few 1e-15 of that scale (measured: at most 2.5e-16, printed by the
// test). 1e-13 leaves room for an unlucky cancellation and stays far below what a wrong term
// gives: each of the four mutations named in the file header gave 1.8e-2 to 6.6e-2 of a scale
// at its worst particle, in every case it applies to.
constexpr double kTolerance = 1e-13;

TEST_P(OneStepForceCheck, EveryForceTorqueAndSpringMatchesABruteForceEvaluation) {
  const Case& k = GetParam();
  static const Cluster cluster = make_cluster(cluster_params(), 20240611);
  std::vector<std::string> kernels = {"sse2"};
  if (__builtin_cpu_supports("avx2")) {
    kernels.push_back("avx2");
  } else {
    std::printf("[ %s ] this CPU has no AVX2: the SSE2 kernel alone is checked\n", name_of(k).c_str());
  }
  const char* saved_env = std::getenv("SEGWAVE_SIMD");
  const std::string saved = saved_env ? saved_env : "";
  double worst = 0.0;
  for (const std::string& kernel : kernels) {
    for (const int threads : {1, 2}) {
      SCOPED_TRACE(kernel + ", " + std::to_string(threads) + " thread(s)");
      const SimulationParams p = params_of(k, threads);
      const SimulationState start = initial_state(p, cluster);
      setenv("SEGWAVE_SIMD", kernel.c_str(), 1);
      Simulation sim{SimulationState(start)};
      if (saved_env) setenv("SEGWAVE_SIMD", saved.c_str(), 1); else unsetenv("SEGWAVE_SIMD");
      ASSERT_EQ(std::string(sim.simd_kernel()), kernel);
      sim.step(/*omega_on=*/true);
      const SimulationState& s = sim.state();
      ASSERT_EQ(s.neighbor_builds, start.neighbor_builds) << "the step must not re-sort the particles";
      const std::size_t n = s.size();
      std::vector<Vec3> x1(n);
      std::vector<std::size_t> at(n);  // engine index of particle id
      for (std::size_t i = 0; i < n; ++i) at[s.id[i]] = i;
      for (std::size_t id = 0; id < n; ++id) x1[id] = s.position[at[id]];
      const Reference ref = reference_step(p, cluster, start.position, x1);

      // The cluster exercises what the check is for (counts over the whole cluster).
      EXPECT_GE(ref.pairs, 40);
      EXPECT_GE(ref.unequal_pairs, 10);
      EXPECT_GE(ref.pairs_below_cap, 10);
      EXPECT_GE(ref.pairs_at_cap, 5);
      EXPECT_GE(ref.attraction, 5) << "contacts where the dashpot pulls (clip_attraction matters)";
      for (int w = 0; w < kNumWallSurfaces; ++w) EXPECT_GE(ref.wall[w], 5) << "surface " << w;
      EXPECT_GE(ref.corners, 2);
      if (k.wall == WallFriction::spring) {
        EXPECT_GE(ref.springs_below_cap_tilted, 5) << "springs below the cap, turned into the plane";
        EXPECT_GE(ref.springs_at_cap, 5) << "springs truncated at the cap";
        EXPECT_GE(ref.stale, 5) << "stale histories on surfaces out of contact";
      } else {
        EXPECT_GE(ref.wall_viscous_below_cap, 5);
        EXPECT_GE(ref.wall_viscous_at_cap, 5);
      }
      if (kernel == kernels.front() && threads == 1)
        std::printf("[ %s ] %d pair contacts (%d small-large; %d below the cap, %d at it), %d pulling dashpots, "
                    "wall contacts %d mantle, %d low cap, %d high cap (%d spheres on two), springs: %d below the cap "
                    "and tilted, %d truncated, %d stale; viscous wall: %d below the cap, %d at it\n",
                    name_of(k).c_str(), ref.pairs, ref.unequal_pairs, ref.pairs_below_cap, ref.pairs_at_cap,
                    ref.attraction, ref.wall[0], ref.wall[1], ref.wall[2], ref.corners, ref.springs_below_cap_tilted,
                    ref.springs_at_cap, ref.stale, ref.wall_viscous_below_cap, ref.wall_viscous_at_cap);
      EXPECT_EQ(s.step, 1);
      EXPECT_EQ(s.drum_angle, p.drum.omega * p.numerics.dt);

      int failures = 0;
      const auto check = [&](const char* what, std::size_t id, const Vec3& engine, const Vec3& expected,
                             double scale) {
        const double error = (engine - expected).norm() / scale;
        worst = std::max(worst, error);
        if (!(error <= kTolerance) && failures++ < 20)
          ADD_FAILURE() << what << " of particle " << id << ": engine " << engine.transpose() << ", reference "
                        << expected.transpose() << ", error " << error << " of its scale " << scale;
      };
      for (std::size_t id = 0; id < n; ++id) {
        const std::size_t i = at[id];
        const int sp = cluster.species[id];
        const double m = mass_of(p, sp), r = radius_of(p, sp), inertia = 0.4 * m * r * r, dt = p.numerics.dt;
        const double v_scale =
            cluster.velocity[id].norm() + 0.5 * dt / m * (cluster.force[id].norm() + ref.force_scale[id]);
        check("position", id, s.position[i], ref.x[id], start.position[id].norm() + dt * v_scale);
        check("force", id, s.force[i], ref.force[id], ref.force_scale[id]);
        check("velocity", id, s.velocity[i], ref.v[id], v_scale);
        if (k.rotation) {
          const double t_scale = r * ref.contact_scale[id];
          check("torque", id, s.torque[i], ref.torque[id], t_scale);
          check("angular velocity", id, s.omega[i], ref.w[id],
                cluster.omega[id].norm() + 0.5 * dt / inertia * (cluster.torque[id].norm() + t_scale));
        } else {
          EXPECT_EQ(s.torque[i], Vec3::Zero()) << "particle " << id << ": no torques without rotation";
          EXPECT_EQ(s.omega[i], Vec3::Zero()) << "particle " << id << ": no spins without rotation";
        }
        for (int w = 0; w < kNumWallSurfaces; ++w) {
          if (ref.spring_scale[w][id] == 0.0) {  // out of contact, or the viscous law: exactly zero
            EXPECT_EQ(s.wall_spring[w][i], Vec3::Zero()) << "wall spring " << w << " of particle " << id;
          } else {
            check(("wall spring " + std::to_string(w)).c_str(), id, s.wall_spring[w][i], ref.spring[w][id],
                  ref.spring_scale[w][id]);
          }
        }
      }
    }
  }
  std::printf("[ %s ] largest error / scale: %.2e (tolerance %.0e)\n", name_of(k).c_str(), worst, kTolerance);
}

std::vector<Case> all_cases() {
  std::vector<Case> out;
  for (const Integrator integrator : {Integrator::velocity_verlet, Integrator::predictor_verlet})
    for (const WallFriction wall : {WallFriction::spring, WallFriction::viscous})
      for (const bool rotation : {true, false})
        for (const bool clip : {false, true}) out.push_back({integrator, wall, rotation, clip});
  return out;
}

INSTANTIATE_TEST_SUITE_P(Models, OneStepForceCheck, ::testing::ValuesIn(all_cases()),
                         [](const auto& info) { return name_of(info.param); });

}  // namespace
