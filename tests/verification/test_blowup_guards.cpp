// Run-time guards: a run stops with BlowUpError as soon as an overlap exceeds
// numerics.blowup_overlap_fraction of the (smaller) radius or a value turns non-finite, and the
// message names the step, the particle id and the offending quantity.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "verification_helpers.h"

using namespace segwave;
using namespace segwave::verification;

namespace {

// Runs up to `steps` steps; returns the BlowUpError message ("" if none) and the step reached.
std::string blowup_message(Simulation& sim, int steps) {
  try {
    sim.run(steps, /*omega_on=*/false);
  } catch (const BlowUpError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A small sphere (id 1) placed 0.7 of its radius deep into a large one (id 2), with a quiet
// sphere (id 0) elsewhere: the first step already exceeds the default fraction 0.25.
TEST(BlowUpGuard, PairOverlapBeyondTheFractionStopsTheRunNamingStepIdsAndOverlap) {
  const SimulationParams p = isolated_params();
  Simulation sim(make_state(p, {{kLarge, Vec3(0, 0.01, 0)}, {kSmall, Vec3(0, 0, 0)}, {kLarge, Vec3(0.0018, 0, 0)}}));
  const std::string msg = blowup_message(sim, 10);
  ASSERT_FALSE(msg.empty()) << "no BlowUpError";
  EXPECT_TRUE(contains(msg, "at step 1 ")) << msg;
  EXPECT_TRUE(contains(msg, "particle id 1") && contains(msg, "particle id 2")) << msg;
  EXPECT_TRUE(contains(msg, "overlap / smaller radius")) << msg;
}

// A small sphere shot at 50 m/s toward the high cap: the contact (omega0 = 3.8e4 /s) cannot stop
// it within 0.25 r, so the run stops some steps later at the wall.
TEST(BlowUpGuard, WallOverlapBeyondTheFractionStopsTheRunNamingStepIdAndOverlap) {
  const SimulationParams p = isolated_params();
  Simulation sim(make_state(p, {{kLarge, Vec3(0.01, 0, 0)}, {kSmall, Vec3(0, 0, 0.03), Vec3(0, 0, 50.0)}}));
  const std::string msg = blowup_message(sim, 100000);
  ASSERT_FALSE(msg.empty()) << "no BlowUpError";
  EXPECT_TRUE(contains(msg, "at step " + std::to_string(sim.state().step) + " ")) << msg;
  EXPECT_TRUE(contains(msg, "particle id 1 (small) and the drum wall")) << msg;
  EXPECT_TRUE(contains(msg, "overlap / radius")) << msg;
}

// A NaN angular velocity of an isolated sphere (id 2) contaminates nothing else: the message
// names that sphere and the quantity.
TEST(BlowUpGuard, NonFiniteAngularVelocityStopsTheRunNamingStepIdAndQuantity) {
  const SimulationParams p = isolated_params();
  std::vector<Body> bodies = {{kSmall, Vec3(0, 0, 0)}, {kLarge, Vec3(0.01, 0, 0)}, {kSmall, Vec3(-0.01, 0, 0)}};
  bodies[2].omega = Vec3(0, std::numeric_limits<double>::quiet_NaN(), 0);
  Simulation sim(make_state(p, bodies));
  const std::string msg = blowup_message(sim, 10);
  ASSERT_FALSE(msg.empty()) << "no BlowUpError";
  EXPECT_TRUE(contains(msg, "at step 1 ")) << msg;
  EXPECT_TRUE(contains(msg, "particle id 2 (small): angular velocity is not finite")) << msg;
}

TEST(BlowUpGuard, NonFiniteVelocityStopsTheRunNamingStepIdAndQuantity) {
  const SimulationParams p = isolated_params();
  std::vector<Body> bodies = {{kSmall, Vec3(0, 0, 0)}, {kLarge, Vec3(0.01, 0, 0)}};
  bodies[1].velocity = Vec3(std::numeric_limits<double>::infinity(), 0, 0);
  Simulation sim(make_state(p, bodies));
  const std::string msg = blowup_message(sim, 10);
  ASSERT_FALSE(msg.empty()) << "no BlowUpError";
  EXPECT_TRUE(contains(msg, "at step 1 ")) << msg;
  // x += dt v makes the position infinite first; the guard reports the first non-finite field.
  EXPECT_TRUE(contains(msg, "particle id 1 (large): position is not finite")) << msg;
}

// The threshold is the parameter, not a constant: a 0.1 r overlap passes at the default 0.25 and
// stops the run at 0.05.
TEST(BlowUpGuard, OverlapThresholdFollowsTheParameter) {
  SimulationParams p = isolated_params();
  const std::vector<Body> bodies = {{kSmall, Vec3(0, 0, 0)}, {kSmall, Vec3(0.0019, 0, 0)}};
  Simulation relaxed(make_state(p, bodies));
  EXPECT_EQ(blowup_message(relaxed, 1), "");
  p.numerics.blowup_overlap_fraction = 0.05;
  Simulation strict(make_state(p, bodies));
  EXPECT_TRUE(contains(blowup_message(strict, 1), "exceeds numerics.blowup_overlap_fraction = 0.05"));
}

}  // namespace

namespace {

// The message and the state at the stop, taking the steps one at a time (step()).
std::pair<std::string, uint64_t> stop_one_step_at_a_time(Simulation& sim, int steps) {
  try {
    for (int k = 0; k < steps; ++k) sim.step(/*omega_on=*/false);
  } catch (const BlowUpError& e) {
    return {e.what(), state_hash(sim.state())};
  }
  return {"", 0};
}

}  // namespace

// run(n) sees a blow-up one step late (its threads do not wait for each other between steps)
// and repeats the steps from its snapshot: the stop must be the one step() gives, with the
// same message and the same state, for several threads too.
TEST(BlowUpGuard, RunStopsAtTheSameStepWithTheSameStateAsStepByStep) {
  for (const int threads : {1, 2, 3}) {
    SimulationParams p = isolated_params();
    p.numerics.threads = threads;
    const std::vector<Body> bodies = {{kLarge, Vec3(0.01, 0, 0)}, {kSmall, Vec3(0, 0, 0.03), Vec3(0, 0, 50.0)},
                                      {kSmall, Vec3(-0.01, 0.005, 0)}, {kLarge, Vec3(0.0, -0.01, -0.02)}};
    Simulation by_run(make_state(p, bodies));
    const std::string msg = blowup_message(by_run, 100000);
    ASSERT_FALSE(msg.empty()) << "no BlowUpError";
    ASSERT_GT(by_run.state().step, 2) << "the stop must come after several steps of one run() call";
    Simulation by_step(make_state(p, bodies));
    const auto [step_msg, step_hash] = stop_one_step_at_a_time(by_step, 100000);
    EXPECT_EQ(msg, step_msg) << threads << " threads";
    EXPECT_EQ(state_hash(by_run.state()), step_hash) << threads << " threads";
    EXPECT_EQ(by_run.state().step, by_step.state().step);
  }
}
