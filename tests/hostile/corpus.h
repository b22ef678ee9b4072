// The byte-level half of the hostile-file corpus: truncations at many offsets and seeded random
// bit flips of a valid file, the same for every reader, plus a scratch directory per test.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "test_support.h"

namespace segwave::hostile {

namespace fs = std::filesystem;

inline std::vector<char> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const fs::path& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

inline void write_text(const fs::path& path, const std::string& text) {
  write_bytes(path, std::vector<char>(text.begin(), text.end()));
}

// Lengths to truncate a file of `size` bytes to: every length up to `dense` (headers live
// there), then `spread` lengths evenly over the rest, and size - 1.
inline std::vector<std::size_t> truncation_lengths(std::size_t size, std::size_t dense = 128, std::size_t spread = 64) {
  std::vector<std::size_t> out;
  for (std::size_t n = 0; n < std::min(dense, size); ++n) out.push_back(n);
  for (std::size_t k = 0; k < spread && size > dense; ++k) out.push_back(dense + (size - dense) * k / spread);
  if (size > 0) out.push_back(size - 1);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// `count` damaged copies of `bytes`, each with 1 to `max_flips` random bits flipped, from a
// fixed seed (the same corpus every run). With `region_end` > 0 the flips fall in the first
// `region_end` bytes only.
struct Flipped {
  std::vector<char> bytes;
  std::string where;  // "bits 123.4, 9876.0" for the trace
};
inline std::vector<Flipped> bit_flips(const std::vector<char>& bytes, int count, uint64_t seed, int max_flips = 4,
                                      std::size_t region_end = 0) {
  std::mt19937_64 rng(seed);
  const std::size_t end = region_end > 0 ? std::min(region_end, bytes.size()) : bytes.size();
  std::vector<Flipped> out;
  if (end == 0) return out;
  for (int k = 0; k < count; ++k) {
    Flipped f{bytes, "bits"};
    const int flips = 1 + static_cast<int>(rng() % static_cast<uint64_t>(max_flips));
    for (int i = 0; i < flips; ++i) {
      const std::size_t at = static_cast<std::size_t>(rng() % end);
      const int bit = static_cast<int>(rng() % 8);
      f.bytes[at] = static_cast<char>(f.bytes[at] ^ (1 << bit));
      // Appended piece by piece: `" " + std::string&&` trips a false -Wrestrict of GCC 12.
      f.where += ' ';
      f.where += std::to_string(at);
      f.where += '.';
      f.where += std::to_string(bit);
    }
    out.push_back(std::move(f));
  }
  return out;
}

// A fresh scratch directory per test, removed afterwards. In /dev/shm where there is one: the
// corpus writes thousands of small files, and the database opens fsync (on a disk under load
// that alone took most of the time).
inline fs::path scratch_root() {
  std::error_code ec;
  if (fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0) return "/dev/shm";
  return fs::temp_directory_path();
}

class Scratch : public test_support::ScratchDirTest {
 protected:
  Scratch() : ScratchDirTest("segwave-hostile-", scratch_root()) {}
};

inline bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace segwave::hostile
