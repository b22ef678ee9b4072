// The compute functions of the observable registry and the recording of a sample. Each compute
// function appends its value(s) for one configuration; what several share (the profile with its
// floor, the contacts, the free surface) is computed once per sample by SampleContext.
#include "observations.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "simulation.h"

namespace segwave {

SampleContext::SampleContext(const Simulation& sim)
    : sim_(&sim), state_(sim.state()), params_(sim.state().params), constants_(&sim.constants()) {}

SampleContext::SampleContext(const SimulationState& state, const SimulationParams& params,
                             const DerivedConstants* constants)
    : state_(state), params_(params), constants_(constants) {}

const SegregationProfile& SampleContext::profile() {
  if (!profile_)
    profile_ = segregation_profile(state_, params_.drum.radius, params_.drum.length, params_.observe.segregation,
                                   params_.scene.seed, state_.step);
  return *profile_;
}

const SegregationWave& SampleContext::wave(HalfDrum side) {
  auto& w = wave_[side == HalfDrum::small_half ? 0 : 1];
  if (!w) w = segregation_wave(profile(), params_.observe.front, side);
  return *w;
}

const ContactStats& SampleContext::contacts() {
  if (!contacts_) {
    const double R = params_.drum.radius, L = params_.drum.length;
    contacts_ = sim_ ? contact_stats(state_, sim_->neighbors(), R, L, params_.observe.segregation)
                     : contact_stats(state_, contact_list(state_, R, L), R, L, params_.observe.segregation);
  }
  return *contacts_;
}

const FreeSurface& SampleContext::surface() {
  if (!surface_) surface_ = free_surface(state_, params_.drum.radius, params_.drum.length);
  return *surface_;
}

const FlowingLayer& SampleContext::flow() {
  if (!flow_) flow_ = flowing_layer(state_, params_.drum.radius, params_.drum.length, surface());
  return *flow_;
}

namespace compute {

namespace {
double per_particle(double count, const SimulationState& s) { return count / static_cast<double>(s.size()); }
template <typename T>
void append(std::vector<double>& column, const std::vector<T>& values) {
  column.insert(column.end(), values.begin(), values.end());
}
}  // namespace

void kinetic_energy(SampleContext& c, std::vector<double>& out) {
  const SimulationState& s = c.state();
  const bool complete = c.constants() && s.velocity.size() == s.size() && s.omega.size() == s.size();
  out.push_back(complete ? segwave::kinetic_energy(s, *c.constants()) : kNoValue);
}
void max_overlap(SampleContext& c, std::vector<double>& out) {
  // The engine's ratio is per smaller radius; the log reports it per smaller diameter.
  out.push_back(c.simulation() ? 0.5 * c.simulation()->last_stats().max_overlap_ratio : c.contacts().max_overlap);
}
void contacts_per_particle(SampleContext& c, std::vector<double>& out) {
  const double pairs = c.simulation() ? static_cast<double>(c.simulation()->last_stats().pair_contacts)
                                      : static_cast<double>(c.contacts().pair_contacts);
  out.push_back(per_particle(2.0 * pairs, c.state()));
}
void wall_contacts_per_particle(SampleContext& c, std::vector<double>& out) {
  const double walls = c.simulation() ? static_cast<double>(c.simulation()->last_stats().wall_contacts)
                                      : static_cast<double>(c.contacts().wall_contacts);
  out.push_back(per_particle(walls, c.state()));
}
void angle_of_repose(SampleContext& c, std::vector<double>& out) {
  out.push_back(std::atan(std::abs(c.surface().slope)) * 180.0 / std::numbers::pi);
}
void q_mean(SampleContext& c, std::vector<double>& out) { out.push_back(c.profile().q_mean); }
void front(SampleContext& c, std::vector<double>& out) { out.push_back(c.wave(HalfDrum::small_half).edge); }
void penetration(SampleContext& c, std::vector<double>& out) {
  out.push_back(penetration_depth(c.profile(), c.params().observe.front));
}
void q_excess_mean(SampleContext& c, std::vector<double>& out) { out.push_back(c.profile().q_excess_mean); }
void q_floor_mean(SampleContext& c, std::vector<double>& out) { out.push_back(c.profile().q_floor_mean); }
void front_peak_z(SampleContext& c, std::vector<double>& out) { out.push_back(c.wave(HalfDrum::small_half).peak_z); }
void front_peak(SampleContext& c, std::vector<double>& out) { out.push_back(c.wave(HalfDrum::small_half).peak); }
void front_high(SampleContext& c, std::vector<double>& out) { out.push_back(c.wave(HalfDrum::large_half).edge); }
void front_high_peak_z(SampleContext& c, std::vector<double>& out) {
  out.push_back(c.wave(HalfDrum::large_half).peak_z);
}
void front_high_peak(SampleContext& c, std::vector<double>& out) { out.push_back(c.wave(HalfDrum::large_half).peak); }
void mixing_index_slices(SampleContext& c, std::vector<double>& out) {
  out.push_back(c.contacts().mixing_index_slices);
}
void mixing_index_drum(SampleContext& c, std::vector<double>& out) { out.push_back(c.contacts().mixing_index_drum); }
void bed_height(SampleContext& c, std::vector<double>& out) { out.push_back(c.surface().intercept); }
void interface_width(SampleContext& c, std::vector<double>& out) {
  out.push_back(segwave::interface_width(c.state(), c.params().drum.length));
}
void flowing_layer_thickness(SampleContext& c, std::vector<double>& out) { out.push_back(c.flow().thickness); }
void surface_speed(SampleContext& c, std::vector<double>& out) { out.push_back(c.flow().surface_speed); }
void q_mean_v1(SampleContext& c, std::vector<double>& out) { out.push_back(c.profile().q_v1_mean); }
void front_v1(SampleContext& c, std::vector<double>& out) {
  out.push_back(wave_front_v1(c.profile(), c.params().observe.front));
}
void n_small(SampleContext& c, std::vector<double>& out) { append(out, c.profile().n_small); }
void n_large(SampleContext& c, std::vector<double>& out) { append(out, c.profile().n_large); }
void q(SampleContext& c, std::vector<double>& out) { append(out, c.profile().q); }
void q_floor(SampleContext& c, std::vector<double>& out) { append(out, c.profile().q_floor); }
void q_floor_sd(SampleContext& c, std::vector<double>& out) { append(out, c.profile().q_floor_sd); }
void q_excess(SampleContext& c, std::vector<double>& out) { append(out, c.profile().q_excess); }
void c_large(SampleContext& c, std::vector<double>& out) { append(out, c.profile().large_volume_fraction); }
void mixing_index(SampleContext& c, std::vector<double>& out) { append(out, c.contacts().mixing_index); }

}  // namespace compute

void check_log(const ObservationLog& log) {
  const std::size_t m = log.samples();
  const auto need = [&](std::string_view name, std::size_t size, std::size_t expected) {
    if (size != expected)
      throw std::invalid_argument("observation log: column " + std::string(name) + " has " + std::to_string(size) +
                                  " entries, expected " + std::to_string(expected));
  };
  need("step", log.step.size(), m);
  need("columns", log.columns.size(), kObservableCount);
  for (std::size_t i = 0; i < kObservableCount; ++i)
    need(kObservables[i].shape == ObservableShape::per_slice ? std::string(kObservables[i].name) + " (samples x slices)"
                                                              : std::string(kObservables[i].name),
         log.columns[i].size(), log.expected_size(i));
  for (std::size_t i = 0; i < m; ++i)
    if (!std::isfinite(log.time[i]))
      throw std::invalid_argument("observation log: sample " + std::to_string(i) + " has a non-finite time");
  for (std::size_t k = 0; k < log.slices(); ++k)
    if (!std::isfinite(log.slice_z[k]))
      throw std::invalid_argument("observation log: slice " + std::to_string(k) + " has a non-finite z");
}

void append_sample(SampleContext& context, ObservationLog& log) {
  check_log(log);
  const std::vector<double>& z = context.profile().z;
  if (log.samples() == 0) {
    log.slice_z = z;
  } else if (log.slice_z != z) {
    throw std::invalid_argument("observation log: the slices changed (" + std::to_string(log.slices()) + " before, " +
                                std::to_string(z.size()) + " now)");
  }
  // Compute every value before appending any, so that a failure leaves the log as it was.
  std::vector<std::vector<double>> values(kObservableCount);
  for (std::size_t i = 0; i < kObservableCount; ++i) {
    kObservables[i].compute(context, values[i]);
    const std::size_t want = kObservables[i].shape == ObservableShape::per_slice ? z.size() : 1;
    if (values[i].size() != want)
      throw std::logic_error("observable " + std::string(kObservables[i].name) + " computed " +
                             std::to_string(values[i].size()) + " values, expected " + std::to_string(want));
  }
  log.step.push_back(context.state().step);
  log.time.push_back(context.state().time);
  for (std::size_t i = 0; i < kObservableCount; ++i)
    log.columns[i].insert(log.columns[i].end(), values[i].begin(), values[i].end());
}

void record_sample(Simulation& sim) {
  SampleContext context(sim);  // reads the particles only, never the log appended to
  append_sample(context, sim.mutable_state().observations);
}

ObservationLog observe_configuration(const SimulationState& state, const SimulationParams& params,
                                     const DerivedConstants* constants) {
  SampleContext context(state, params, constants);
  ObservationLog log;
  append_sample(context, log);
  return log;
}

}  // namespace segwave
