// What several test suites share: a scratch directory per test, and the drum the small test
// scenes start from. Header-only; every suite's CMakeLists.txt adds tests/common to its include
// path (tests/CMakeLists.txt).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <utility>

#include "params.h"

namespace segwave::test_support {

// A fresh directory <root>/<prefix><suite>-<test>-<pid> for each test, removed afterwards.
class ScratchDirTest : public ::testing::Test {
 protected:
  explicit ScratchDirTest(std::string prefix, std::filesystem::path root = std::filesystem::temp_directory_path())
      : prefix_(std::move(prefix)), root_(std::move(root)) {}
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = root_ / (prefix_ + info->test_suite_name() + "-" + info->name() + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;

 private:
  std::string prefix_;
  std::filesystem::path root_;
};

// The paper's spheres in a drum of this radius and length [m], the counts from the fill fraction
// (n_total = 0; set n_small and n_large to fix them), the small spheres twice as dense as the
// large (region A, where segregation is strong and quick).
inline SimulationParams small_test_drum(double radius, double length) {
  SimulationParams p;
  p.drum.radius = radius;
  p.drum.length = length;
  p.scene.n_total = 0;
  p.scene.species[kSmall].density = 2.0 * p.scene.species[kLarge].density;
  return p;
}

}  // namespace segwave::test_support
