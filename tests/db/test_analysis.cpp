// db/analysis: q_inf over the plateau window, front arrival, penetration, against hand values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "analysis.h"

namespace segwave::db {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Samples at the given times with the given q_mean; every other per-sample observable 0, the
// fronts NaN; no slices.
ObservationLog log_of(const std::vector<double>& times, const std::vector<double>& q_mean) {
  ObservationLog log;
  for (std::size_t i = 0; i < times.size(); ++i) {
    log.step.push_back(static_cast<int64_t>(i) * 100);
    log.time.push_back(times[i]);
    for (std::size_t c = 0; c < kObservableCount; ++c)
      if (kObservables[c].shape == ObservableShape::per_sample) log.columns[c].push_back(0.0);
    log[obs("q_mean")].back() = q_mean[i];
    log[obs("front")].back() = kNaN;
    log[obs("front_high")].back() = kNaN;
  }
  return log;
}

TEST(PlateauAverage, MeanAndStandardErrorsMatchHandValues) {
  const auto log = log_of({0, 1, 2, 3, 4, 5}, {0.0, 0.1, 0.5, 0.6, 0.7, 0.6});
  const PlateauStats s = plateau_average(log, 2.0, 5.0);  // 0.5 0.6 0.7 0.6
  EXPECT_EQ(s.samples, 4);
  EXPECT_NEAR(s.mean, 0.6, 1e-15);
  // sd = sqrt((0.01 + 0 + 0.01 + 0) / 3); stderr = sd / 2
  EXPECT_NEAR(s.standard_error, std::sqrt(0.02 / 3.0) / 2.0, 1e-15);
  // two blocks of two: means 0.55 and 0.65; sd = sqrt(2 * 0.05^2 / 1); / sqrt(2) = 0.05
  EXPECT_NEAR(s.block_standard_error, 0.05, 1e-15);
}

TEST(PlateauAverage, WindowIsInclusiveAtBothEnds) {
  const auto log = log_of({0, 1, 2, 3}, {1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(plateau_average(log, 1.0, 2.0).samples, 2);
  EXPECT_DOUBLE_EQ(plateau_average(log, 1.0, 2.0).mean, 2.5);
  EXPECT_DOUBLE_EQ(plateau_average(log, 3.0, 3.0).mean, 4.0);
}

TEST(PlateauAverage, SampleTimesAWholeStepOffTheNominalTimeStillCount) {
  // Sample times are whole steps: 1.9999999 is the sample "at 2 s".
  const auto log = log_of({0, 0.9999999, 1.9999999, 3.0000001}, {1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(plateau_average(log, 1.0, 3.0).samples, 3);
  EXPECT_EQ(plateau_average(log, 1.1, 2.9).samples, 1);
}

TEST(PlateauAverage, OpenEndTakesEverySampleFromTheStart) {
  const auto log = log_of({0, 1, 2, 3}, {1.0, 2.0, 3.0, 4.0});
  const PlateauStats s = plateau_average(log, PlateauWindow{2.0});
  EXPECT_EQ(s.samples, 2);
  EXPECT_DOUBLE_EQ(s.mean, 3.5);
  EXPECT_TRUE(std::isnan(s.block_standard_error));  // fewer than 4 samples
}

TEST(PlateauAverage, EmptyWindowGivesNaNAndNoSamples) {
  const auto log = log_of({0, 1, 2}, {1.0, 2.0, 3.0});
  const PlateauStats s = plateau_average(log, 10.0, 20.0);
  EXPECT_EQ(s.samples, 0);
  EXPECT_TRUE(std::isnan(s.mean));
  EXPECT_TRUE(std::isnan(s.standard_error));
}

TEST(PlateauAverage, SingleSampleHasAMeanButNoStandardError) {
  const auto log = log_of({0, 1, 2}, {1.0, 2.0, 3.0});
  const PlateauStats s = plateau_average(log, 2.0, 2.0);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_TRUE(std::isnan(s.standard_error));
}

TEST(PlateauAverage, NonFiniteSamplesAreSkipped) {
  const auto log = log_of({0, 1, 2}, {1.0, kNaN, 3.0});
  const PlateauStats s = plateau_average(log, 0.0, 2.0);
  EXPECT_EQ(s.samples, 2);
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
}

TEST(PlateauAverage, BlocksDropTheLeftoverSamplesAtTheWindowStart) {
  // n = 5: B = 2 blocks of 2, the first sample dropped: blocks {2, 4} and {6, 8}.
  const auto log = log_of({0, 1, 2, 3, 4}, {100.0, 2.0, 4.0, 6.0, 8.0});
  const PlateauStats s = plateau_average(log, 0.0, 4.0);
  // block means 3 and 7: sd = sqrt(8), / sqrt(2) = 2
  EXPECT_NEAR(s.block_standard_error, 2.0, 1e-14);
}

TEST(PlateauAverage, RejectsAReversedOrNaNWindow) {
  const auto log = log_of({0, 1}, {1.0, 2.0});
  EXPECT_THROW(plateau_average(log, 2.0, 1.0), std::invalid_argument);
  EXPECT_THROW(plateau_average(log, kNaN, 1.0), std::invalid_argument);
}

TEST(FrontArrivalTime, IsTheFirstSampleWhoseFrontLiesInTheEndSlice) {
  // Slices of 0.25 centred at -0.375, -0.125, 0.125, 0.375 (exact in binary): the low end slice
  // is [-0.5, -0.25). A wave whose run includes it has its leading edge below -0.25
  // (docs/observables.md).
  auto log = log_of({0, 1, 2, 3, 4}, {0, 0, 0, 0, 0});
  log.slice_z = {-0.375, -0.125, 0.125, 0.375};
  log[obs("front")] = {kNaN, -0.1, -0.25, -0.2501, -0.5};
  EXPECT_DOUBLE_EQ(front_arrival_time(log), 3.0);
}

TEST(FrontArrivalTime, IsNaNWhenTheFrontNeverArrives) {
  auto log = log_of({0, 1, 2}, {0, 0, 0});
  log.slice_z = {-0.375, -0.125, 0.125, 0.375};
  log[obs("front")] = {kNaN, -0.1, -0.25};  // on the boundary: still in the second slice
  EXPECT_TRUE(std::isnan(front_arrival_time(log)));
  log.slice_z.clear();
  EXPECT_TRUE(std::isnan(front_arrival_time(log)));
}

TEST(FrontArrivalTime, TheLargeHalfWaveArrivesAtTheHighCap) {
  // The last slice may be narrower: slices [-0.5, -0.25), [-0.25, 0), [0, 0.25), [0.25, 0.375].
  auto log = log_of({0, 1, 2, 3}, {0, 0, 0, 0});
  log.slice_z = {-0.375, -0.125, 0.125, 0.3125};
  log[obs("front_high")] = {kNaN, 0.2, 0.25, 0.2501};
  EXPECT_DOUBLE_EQ(front_high_arrival_time(log), 3.0);
  EXPECT_TRUE(std::isnan(front_arrival_time(log)));
}

TEST(PenetrationMax, IsTheMostNegativePenetration) {
  auto log = log_of({0, 1, 2, 3}, {0, 0, 0, 0});
  log[obs("penetration")] = {0.0, -0.005, -0.015, -0.01};
  EXPECT_DOUBLE_EQ(penetration_max(log), -0.015);
  log[obs("penetration")] = {kNaN, 0.0, 0.0, 0.0};
  EXPECT_DOUBLE_EQ(penetration_max(log), 0.0);
  EXPECT_TRUE(std::isnan(penetration_max(ObservationLog{})));
}

TEST(PlateauAverages, OneEntryPerPlateauObservableOfTheRegistryWithQInfFirst) {
  const std::vector<std::size_t>& list = plateau_observables();
  ASSERT_GE(list.size(), 4u);
  EXPECT_EQ(kObservables[list[0]].name, "q_mean");
  EXPECT_EQ(kObservables[list[0]].plateau, "q_inf");
  auto log = log_of({0, 1, 2, 3}, {0.1, 0.2, 0.3, 0.4});
  log[obs("q_excess_mean")] = {1.0, 2.0, 3.0, 5.0};
  const std::vector<PlateauStats> all = plateau_averages(log, PlateauWindow{2.0, 3.0});
  ASSERT_EQ(all.size(), list.size());
  EXPECT_DOUBLE_EQ(all[0].mean, 0.35);
  for (std::size_t k = 0; k < list.size(); ++k)
    if (kObservables[list[k]].name == "q_excess_mean") EXPECT_DOUBLE_EQ(all[k].mean, 4.0);
}

TEST(CheckLog, NamesTheColumnOfTheWrongLength) {
  auto log = log_of({0, 1}, {0, 0});
  log[obs("front")].pop_back();
  try {
    check_log(log);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("front"), std::string::npos) << e.what();
  }
  auto profile = log_of({0, 1}, {0, 0});
  profile.slice_z = {0.0, 1.0};
  profile[obs("q")] = {0, 0, 0};
  EXPECT_THROW(check_log(profile), std::invalid_argument);
}

}  // namespace
}  // namespace segwave::db
