#include "scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "rng.h"

namespace segwave {

namespace {

std::string count_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// Lattice sites with nearest-neighbour distance `spacing` inside the cylinder of radius
// `reach` and z in [z_lo, z_hi], lowest (y) first, ties broken by z then x.
// Lattice cells the builder may walk: a drum of 1 m radius and length filled with 2 mm spheres
// has about 2.4e8; far more means a drum thousands of particle diameters wide (a huge number in
// a sweep or parameter file), which would take hours and gigabytes before failing.
constexpr double kMaxLatticeCells = 1e9;

std::vector<Vec3> lattice_sites(bool fcc, double spacing, double reach, double z_lo, double z_hi) {
  const double a = fcc ? std::sqrt(2.0) * spacing : spacing;  // cubic cell edge
  const std::vector<Vec3> basis = fcc ? std::vector<Vec3>{{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}}
                                      : std::vector<Vec3>{{0, 0, 0}};
  // In double first: the int conversions below are only defined for counts an int holds.
  const double cells_xy = std::ceil(2.0 * reach / a) + 1, cells_z = std::ceil((z_hi - z_lo) / a) + 1;
  if (!(cells_xy * cells_xy * cells_z * static_cast<double>(basis.size()) <= kMaxLatticeCells))
    throw std::invalid_argument("scene: the drum is " + count_text(cells_xy) + " x " + count_text(cells_xy) + " x " +
                                count_text(cells_z) +
                                " placement lattice cells of a particle's diameter, more than the builder walks (1e9)");
  const int nxy = static_cast<int>(cells_xy);
  const int nz = static_cast<int>(cells_z);
  std::vector<Vec3> sites;
  for (int iy = 0; iy < nxy; ++iy)
    for (int iz = 0; iz < nz; ++iz)
      for (int ix = 0; ix < nxy; ++ix)
        for (const Vec3& b : basis) {
          const Vec3 x(-reach + (ix + b.x()) * a, -reach + (iy + b.y()) * a, z_lo + (iz + b.z()) * a);
          if (x.z() > z_hi || x.x() * x.x() + x.y() * x.y() > reach * reach) continue;
          sites.push_back(x);
        }
  std::sort(sites.begin(), sites.end(), [](const Vec3& p, const Vec3& q) {
    if (p.y() != q.y()) return p.y() < q.y();
    if (p.z() != q.z()) return p.z() < q.z();
    return p.x() < q.x();
  });
  return sites;
}
}  // namespace

ParticleCounts particle_counts(const SimulationParams& p) {
  const SceneParams& sc = p.scene;
  const double v_small = sphere_volume_of_diameter(sc.species[kSmall].diameter);
  const double v_large = sphere_volume_of_diameter(sc.species[kLarge].diameter);
  ParticleCounts c;
  // The counts in double first: llround of a count beyond int64 is undefined.
  double small = 0, large = 0;
  if (sc.n_small > 0 && sc.n_large > 0) {
    small = static_cast<double>(sc.n_small);
    large = static_cast<double>(sc.n_large);
  } else if (sc.n_total > 0) {
    // Equal bed volumes: n_s v_s = n_l v_l, n_s + n_l = n_total.
    large = static_cast<double>(sc.n_total) / (1.0 + v_large / v_small);
  } else {
    // Each half of the drum holds a bed of fill_fraction of its volume at solid_fraction.
    const double half_volume = std::numbers::pi * p.drum.radius * p.drum.radius * 0.5 * p.drum.length;
    const double solid = sc.fill_fraction * half_volume * sc.solid_fraction;
    small = solid / v_small;
    large = solid / v_large;
  }
  const double total = sc.n_total > 0 && !(sc.n_small > 0 && sc.n_large > 0) ? static_cast<double>(sc.n_total)
                                                                              : small + large;
  if (!(total <= static_cast<double>(kMaxParticles)))
    throw std::invalid_argument("scene: " + count_text(total) + " particles, more than a scene may hold (" +
                                count_text(static_cast<double>(kMaxParticles)) + ")");
  if (sc.n_small > 0 && sc.n_large > 0) {
    c = {sc.n_small, sc.n_large};
  } else if (sc.n_total > 0) {
    c.large = std::llround(large);
    c.small = sc.n_total - c.large;
  } else {
    c.small = std::llround(small);
    c.large = std::llround(large);
  }
  if (c.small <= 0 || c.large <= 0)
    throw std::invalid_argument("scene: particle counts small = " + std::to_string(c.small) + ", large = " +
                                std::to_string(c.large) + ": both species need at least one particle");
  return c;
}

SimulationState place_particles(const SimulationParams& p) {
  validate(p);
  const ParticleCounts counts = particle_counts(p);
  const double R = p.drum.radius, half_length = 0.5 * p.drum.length;
  Rng rng(p.scene.seed);
  SimulationState s;
  s.params = p;
  const int64_t total = counts.small + counts.large;
  s.id.reserve(total);

  for (int sp = 0; sp < kNumSpecies; ++sp) {
    const int64_t want = sp == kSmall ? counts.small : counts.large;
    const double d = p.scene.species[sp].diameter, r = 0.5 * d;
    const double spacing = 1.02 * d;       // lattice pitch
    const double jitter = 0.009 * d;       // |jitter| < (spacing - d) / 2: never overlapping
    const double margin = jitter + 0.005 * d;  // clearance from walls and the interface plane
    // z range of this species' half: small in [-L/2, 0), large in (0, L/2].
    const double z_lo = sp == kSmall ? -half_length + r + margin : r + margin;
    const double z_hi = sp == kSmall ? -r - margin : half_length - r - margin;
    const double reach = R - r - margin - jitter * std::sqrt(3.0);
    // A loose simple-cubic lattice collapses into a random packing while settling; small
    // drums, where it has too few sites, get a face-centred cubic lattice instead.
    std::vector<Vec3> sites = lattice_sites(false, spacing, reach, z_lo, z_hi);
    if (static_cast<int64_t>(sites.size()) < want) sites = lattice_sites(true, spacing, reach, z_lo, z_hi);
    if (static_cast<int64_t>(sites.size()) < want)
      throw std::invalid_argument("scene: " + std::to_string(want) + std::string(sp == kSmall ? " small" : " large") +
                                  " particles do not fit into their half of the drum (at most " +
                                  std::to_string(sites.size()) + " on the placement lattice)");
    for (int64_t k = 0; k < want; ++k) {
      Vec3 x = sites[k];
      for (int a = 0; a < 3; ++a) x[a] += jitter * (2.0 * rng.uniform() - 1.0);
      s.id.push_back(static_cast<int32_t>(s.id.size()));
      s.species.push_back(static_cast<uint8_t>(sp));
      s.radius.push_back(r);
      s.position.push_back(x);
    }
  }
  const std::size_t n = s.id.size();
  s.velocity.assign(n, Vec3::Zero());
  s.omega.assign(n, Vec3::Zero());
  for (auto& w : s.wall_spring) w.assign(n, Vec3::Zero());
  s.rng_state = rng.state();
  return s;
}

double rms_speed(const SimulationState& s) {
  if (s.size() == 0) return 0.0;
  double sum = 0.0;
  for (const Vec3& v : s.velocity) sum += v.squaredNorm();
  return std::sqrt(sum / static_cast<double>(s.size()));
}

SettleReport settle(Simulation& sim, const std::function<void(const SettleReport&)>& progress,
                    const std::function<bool()>& stop) {
  const SimulationParams& p = sim.state().params;
  const DerivedConstants& c = sim.constants();
  SettleReport rep;
  // A speed scale of the bed's own geometry, sqrt(g d_small): the criterion does not depend on
  // the densities, so every density ratio of a sweep starts from an equally quiet bed.
  rep.speed_threshold = p.scene.settle_speed_fraction * std::sqrt(p.drum.gravity * p.scene.species[kSmall].diameter);
  constexpr int kCheckEvery = 200;
  const int64_t max_steps = static_cast<int64_t>(std::ceil(p.scene.settle_max_time / c.dt));
  sim.set_divider(true);
  while (true) {
    sim.run(kCheckEvery, /*omega_on=*/false);
    rep.steps += kCheckEvery;
    rep.time = static_cast<double>(rep.steps) * c.dt;
    rep.rms_speed = rms_speed(sim.state());
    rep.ke_per_particle = kinetic_energy(sim.state(), c);
    if (progress) progress(rep);
    if (stop && stop()) {
      rep.stopped = true;
      return rep;
    }
    // Require a minimum of 0.05 s so a bed placed at rest is not taken as settled before it falls.
    if (rep.rms_speed < rep.speed_threshold && rep.time >= 0.05) break;
    if (rep.steps >= max_steps)
      throw std::runtime_error("scene: the bed did not settle within scene.settle_max_time = " +
                               std::to_string(p.scene.settle_max_time) + " s (rms particle speed " +
                               std::to_string(rep.rms_speed) + " m/s, threshold scene.settle_speed_fraction * "
                               "sqrt(g d_small) = " + std::to_string(rep.speed_threshold) + " m/s)");
  }
  sim.set_divider(false);
  sim.reset_clock();
  return rep;
}

Simulation build_scene(const SimulationParams& p, SettleReport* report,
                       const std::function<void(const SettleReport&)>& progress) {
  Simulation sim(place_particles(p));
  SettleReport rep = settle(sim, progress);
  if (report) *report = rep;
  return sim;
}

}  // namespace segwave
