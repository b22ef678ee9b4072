// SimulationState: everything a restart needs, and nothing derived that could disagree.
// SI units. Per-particle fields are structure-of-arrays in the current particle order
// (particles are re-sorted by neighbour cell at every list rebuild; `id` is the stable
// identity). Never resized during a run.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "observable_registry.h"
#include "params.h"

namespace segwave {

using Vec3 = Eigen::Vector3d;

// Wall surfaces that carry a tangential-spring history per particle.
enum WallSurface : int { kMantle = 0, kCapLow = 1, kCapHigh = 2, kNumWallSurfaces = 3 };

// The observations a run records as it goes (engine/observations.h): one column per entry of
// the observable registry (engine/observable_registry.h), one entry (per-sample) or one row of
// slices (per-slice, row-major) per sample, in time order. Part of the state, so a checkpoint
// carries them and a resumed run continues the same record.
struct ObservationLog {
  std::vector<int64_t> step;
  std::vector<double> time;      // [s]
  std::vector<double> slice_z;   // slice centres [m], fixed for the run (empty until the first sample)
  std::vector<std::vector<double>> columns = std::vector<std::vector<double>>(kObservableCount);

  std::vector<double>& operator[](ObservableId id) { return columns[id.index]; }
  const std::vector<double>& operator[](ObservableId id) const { return columns[id.index]; }
  std::size_t samples() const { return time.size(); }
  std::size_t slices() const { return slice_z.size(); }
  // The length column `index` must have: samples, or samples x slices.
  std::size_t expected_size(std::size_t index) const {
    return kObservables[index].shape == ObservableShape::per_slice ? samples() * slices() : samples();
  }
};

struct SimulationState {
  SimulationParams params;

  // Particles.
  std::vector<int32_t> id;        // stable identity, 0..N-1 at construction
  std::vector<uint8_t> species;   // kSmall or kLarge
  std::vector<double> radius;     // [m]
  std::vector<Vec3> position;     // [m]
  std::vector<Vec3> velocity;     // [m/s], at the step boundary
  std::vector<Vec3> omega;        // angular velocity [rad/s]
  std::vector<Vec3> force;        // total force at the current positions [N] (velocity Verlet's first kick)
  std::vector<Vec3> torque;       // total torque [N m]
  // Static-friction spring of each particle on each wall surface: integral of the tangential
  // slip velocity [m], kept in the tangent plane, zero while out of contact.
  std::array<std::vector<Vec3>, kNumWallSurfaces> wall_spring;

  // Neighbour list: the positions at the last rebuild; the list is a pure function of these
  // and the particle order, so it is rebuilt identically after a restart.
  std::vector<Vec3> reference_position;
  int64_t neighbor_builds = 0;

  int64_t step = 0;          // steps since rotation started (t = 0)
  double time = 0.0;         // step * dt [s]
  double drum_angle = 0.0;   // omega * time [rad]
  uint64_t rng_state = 0;    // state of the scene builder's generator after placement

  ObservationLog observations;

  std::size_t size() const { return id.size(); }
};

// 64-bit FNV-1a over the bits of every per-particle array, in storage order (not id order: a
// neighbour-list rebuild re-sorts the arrays, and the same particles stored in another order
// hash differently), then the counters and the observation log: equal hashes mean
// bit-identical states.
uint64_t state_hash(const SimulationState& s);
std::string hex64(uint64_t v);

}  // namespace segwave
