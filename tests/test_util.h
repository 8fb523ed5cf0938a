// Helpers shared by lhmap's tests: seeded random transforms, temporary folders, KITTI fixtures.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/sim/sim_options.h"

namespace lhmap::test {

/// A fresh empty folder under the system temp dir, removed when the object goes out of scope.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

/// A rigid transform with a uniformly random rotation and a translation in [-scale, scale]^3.
Rigid3d RandomRigid(std::mt19937_64& rng, double translation_scale = 10.0);

/// A rotation of exactly `angle_deg` about a random axis and a translation of exactly
/// `distance_m` in a random direction.
Rigid3d FixedSizePerturbation(std::mt19937_64& rng, double distance_m, double angle_deg);

/// KITTI odometry sequence 00's published calib.txt (P0..P3, Tr).
extern const char* const kKitti00Calib;

struct KittiFixtureOptions {
  std::string sequence = "00";
  int num_frames = 3;
  int width = 64;
  int height = 20;
  int points_per_scan = 50;
  bool crlf = false;
  bool write_poses = true;
};

/// Writes a small KITTI-format sequence under `root` and returns the camera-0 poses it wrote.
std::vector<Rigid3d> WriteKittiFixture(const std::string& root, const KittiFixtureOptions& options);

void WriteText(const std::string& path, const std::string& text);

/// 0 .. n - 1 in a random order drawn from `seed` (the same for the same seed).
std::vector<size_t> ShuffledOrder(size_t n, uint64_t seed);

/// `items` rearranged: element k of the result is items[order[k]].
template <typename T>
std::vector<T> Permuted(const std::vector<T>& items, const std::vector<size_t>& order) {
  std::vector<T> out;
  out.reserve(order.size());
  for (const size_t k : order) out.push_back(items.at(k));
  return out;
}

/// A CSV row's fields split at its commas, empty ones (a trailing one too) kept.
std::vector<std::string> SplitCsvFields(const std::string& row);

/// The message of the std::invalid_argument an options struct's Check() throws, "" if it passes.
template <typename Options>
std::string CheckError(const Options& options) {
  try {
    options.Check();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// configs/sim/tiny.yaml, optionally with another number of frames.
SimOptions TinySimOptions(int frames = -1);
/// Simulates the tiny sequence 00 into `root`.
void SimulateTiny(const std::string& root, int frames = -1);

}  // namespace lhmap::test
