// The LHMap file (docs/maps.md, "LHMap files"): version 2 round-trips within its grid, version 3
// (no source indices) holds the same points in fewer bytes, the earlier version 1 still reads, and
// damaged files are named.
#include "lhmap/core/lhmap_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>

#include "lhmap/core/io.h"
#include "test_util.h"

namespace lhmap {
namespace {

// A map spread over several tiles (327.68 m a side at 5 mm), some below zero, with KITTI-like
// intensities and every third source point kept.
LHMapFile SpreadLHMap(size_t n) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<float> coordinate(-500.0f, 900.0f), unit(0.0f, 1.0f);
  LHMapFile m;
  for (size_t i = 0; i < n; ++i) {
    m.points.points.emplace_back(coordinate(rng), 0.02f * coordinate(rng), coordinate(rng));
    m.points.intensity.push_back(unit(rng));
    m.source_index.push_back(static_cast<uint32_t>(3 * i + 1));
  }
  m.source_points = 3 * n + 2;
  m.points_per_frame = 1500;
  m.selection = "network";
  return m;
}

// Version 1's layout, written byte by byte: float32 x y z intensity, uint32 source index.
std::string VersionOneBytes(const LHMapFile& m) {
  std::string out("LHMAP\0v1", 8);
  auto put = [&out](const auto& v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  put(uint64_t{m.points.size()});
  put(m.source_points);
  put(m.points_per_frame);
  put(static_cast<uint32_t>(m.selection.size()));
  out += m.selection;
  for (size_t i = 0; i < m.points.size(); ++i) {
    for (int a = 0; a < 3; ++a) put(m.points.points[i][a]);
    put(m.points.intensity[i]);
    put(m.source_index[i]);
  }
  return out;
}

// Where a file of `m` holds its uint32 flags: after the magic, the two counts, the points per
// frame, the selection's length and its text; the grid step follows them.
size_t FlagsAt(const LHMapFile& m) { return 8 + 8 + 8 + 4 + 4 + m.selection.size(); }

// `bytes` with the uint32 flags at `flags_at` set to `flags`, which the reader must refuse.
void ExpectFlagsRefused(std::string bytes, size_t flags_at, uint32_t flags,
                        const test::TempDir& dir) {
  std::memcpy(&bytes[flags_at], &flags, sizeof(flags));
  test::WriteText(dir / "flags.lhmap", bytes);
  EXPECT_THROW(ReadLHMap(dir / "flags.lhmap"), FileError) << flags;
}

// Every cut of a file's `bytes`, and the file with a byte more, is refused with a FileError (never
// a crash or a shorter map).
void ExpectEveryCutAndALongerFileRefused(const std::string& bytes, const test::TempDir& dir) {
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    test::WriteText(dir / "cut.lhmap", bytes.substr(0, cut));
    EXPECT_THROW(ReadLHMap(dir / "cut.lhmap"), FileError) << cut;
  }
  test::WriteText(dir / "long.lhmap", bytes + "x");
  EXPECT_THROW(ReadLHMap(dir / "long.lhmap"), FileError);
}

TEST(LHMapFile, VersionTwoRoundTripsWithinItsGridInUnderNineBytesAPoint) {
  test::TempDir dir;
  const LHMapFile m = SpreadLHMap(5000);
  WriteLHMap(dir / "m.lhmap", m);
  const LHMapFile read = ReadLHMap(dir / "m.lhmap");
  EXPECT_EQ(read.source_points, m.source_points);
  EXPECT_EQ(read.points_per_frame, m.points_per_frame);
  EXPECT_EQ(read.selection, m.selection);
  ASSERT_EQ(read.source_index, m.source_index);  // back in source order
  // Half a grid step per axis, plus float rounding at ~1 km.
  constexpr double kCoordinateTolerance = kLHMapStepM / 2 + 1e-4;
  constexpr double kIntensityTolerance = 0.5 / 255 + 1e-6;  // half an 8-bit level of [0, 1]
  for (size_t i = 0; i < m.points.size(); ++i) {
    ASSERT_LE((read.points.points[i] - m.points.points[i]).cwiseAbs().maxCoeff(),
              kCoordinateTolerance)
        << i;
    ASSERT_NEAR(read.points.intensity[i], m.points.intensity[i], kIntensityTolerance) << i;
  }
  // 7 bytes a point, one or two for its index's gap (this map's ~40 tiles interleave in source
  // order), a header and 20 bytes a tile: under half of version 1's 20 bytes a point.
  constexpr size_t kHeaderAndTiles = 1000;
  const size_t bytes = ReadTextFile(dir / "m.lhmap").size();
  EXPECT_LE(bytes, m.points.size() * 9 + kHeaderAndTiles);
  // Writing what was read gives the same file: the grid is stable.
  WriteLHMap(dir / "again.lhmap", read);
  EXPECT_EQ(ReadTextFile(dir / "again.lhmap"), ReadTextFile(dir / "m.lhmap"));
}

// A street-like cloud as an LHMap keeps it: points on two walls and a road, 0.1 m apart and
// jittered, over 150 m, no source indices.
LHMapFile StreetLHMap() {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> jitter(-0.1f, 0.1f), unit(0.0f, 1.0f);
  LHMapFile m;
  for (float x = 0.0f; x < 150.0f; x += 0.1f) {
    for (float s = -6.0f; s < 6.0f; s += 0.1f) {
      const float wall_z = s + 6.0f;  // 0 to 12 m up the walls
      for (const Eigen::Vector3f& p :
           {Eigen::Vector3f(x, s, 0.0f), Eigen::Vector3f(x, -8.0f, wall_z),
            Eigen::Vector3f(x, 8.0f, wall_z)}) {
        if (unit(rng) > 0.2f) continue;  // an LHMap keeps a fifth of them
        m.points.points.push_back(p +
                                  Eigen::Vector3f(jitter(rng), jitter(rng), 0.2f * jitter(rng)));
        m.points.intensity.push_back(unit(rng));
      }
    }
  }
  m.source_points = 5 * m.points.size();
  m.points_per_frame = 1500;
  m.selection = "random";
  return m;
}

// The points of `m` in a fixed order (with their intensities), to compare files of another order.
std::vector<std::array<float, 4>> Sorted(const LHMapFile& m) {
  std::vector<std::array<float, 4>> v;
  for (size_t i = 0; i < m.points.size(); ++i) {
    const Eigen::Vector3f& p = m.points.points[i];
    v.push_back({p.x(), p.y(), p.z(), m.points.intensity[i]});
  }
  std::sort(v.begin(), v.end());
  return v;
}

TEST(LHMapFile, VersionThreeHoldsTheSamePointsInFewerBytes) {
  test::TempDir dir;
  for (const bool spread : {false, true}) {
    SCOPED_TRACE(spread);
    LHMapFile bare = spread ? SpreadLHMap(5000) : StreetLHMap();
    bare.source_index.clear();
    LHMapFile indexed = bare;
    for (size_t i = 0; i < indexed.points.size(); ++i) {
      indexed.source_index.push_back(static_cast<uint32_t>(i));
    }
    WriteLHMap(dir / "v2.lhmap", indexed);
    WriteLHMap(dir / "v3.lhmap", bare);
    const std::string bytes = ReadTextFile(dir / "v3.lhmap");
    ASSERT_EQ(bytes.substr(0, 8), std::string("LHMAP\0v3", 8));
    const LHMapFile two = ReadLHMap(dir / "v2.lhmap"), three = ReadLHMap(dir / "v3.lhmap");
    EXPECT_TRUE(three.source_index.empty());
    EXPECT_EQ(three.source_points, bare.source_points);
    EXPECT_EQ(three.selection, bare.selection);
    // The same grid points and intensity codes as version 2, in another order.
    ASSERT_EQ(three.points.size(), bare.points.size());
    EXPECT_EQ(Sorted(three), Sorted(two));
    // Stable: what was read writes the same file.
    WriteLHMap(dir / "again.lhmap", three);
    EXPECT_EQ(ReadTextFile(dir / "again.lhmap"), bytes);
    const size_t v2_bytes = ReadTextFile(dir / "v2.lhmap").size();
    if (!spread) {
      // On a street's density: under 4 bytes a point (3 or fewer for its Morton key's gap, one
      // for its intensity) against version 2's 8.
      EXPECT_LT(bytes.size(), 4 * bare.points.size()) << bare.points.size();
      EXPECT_LT(bytes.size(), v2_bytes / 2);
    } else {
      EXPECT_LT(bytes.size(), v2_bytes);  // sparse: the keys' gaps are long
    }
  }
}

TEST(LHMapFile, BadVersionThreeInputIsNamed) {
  test::TempDir dir;
  LHMapFile m = StreetLHMap();
  m.points.points.resize(60);
  m.points.intensity.resize(60);
  WriteLHMap(dir / "m.lhmap", m);
  const std::string bytes = ReadTextFile(dir / "m.lhmap");
  ExpectEveryCutAndALongerFileRefused(bytes, dir);
  // Version 3 has no flags: source indices are version 2's.
  const size_t flags_at = FlagsAt(m);
  ExpectFlagsRefused(bytes, flags_at, 1, dir);
  // One point whose key lies past a tile's 48 bits.
  std::string past = bytes.substr(0, flags_at + 4 + 8 + 4 + 4);
  auto put = [&past](const auto& v) { past.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  std::memcpy(&past[8], "\1\0\0\0\0\0\0\0", 8);  // one point
  put(uint64_t{1});                              // one tile
  for (int a = 0; a < 3; ++a) put(int32_t{0});
  put(uint64_t{1});
  for (int k = 0; k < 6; ++k) past.push_back(static_cast<char>(0x80));
  past.push_back(static_cast<char>(0x40));  // 2^48
  past.push_back('\0');                     // its intensity
  test::WriteText(dir / "past.lhmap", past);
  try {
    ReadLHMap(dir / "past.lhmap");
    ADD_FAILURE() << "a key past the tile was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("past the tile"), std::string::npos) << e.what();
  }
}

TEST(LHMapFile, VersionOneStillReadsAndFilesWithoutSourceIndicesRoundTrip) {
  test::TempDir dir;
  const LHMapFile m = SpreadLHMap(50);
  test::WriteText(dir / "v1.lhmap", VersionOneBytes(m));
  const LHMapFile v1 = ReadLHMap(dir / "v1.lhmap");
  ASSERT_EQ(v1.points.size(), m.points.size());
  EXPECT_EQ(v1.points.points, m.points.points);  // bit for bit: version 1 stores float32
  EXPECT_EQ(v1.points.intensity, m.points.intensity);
  EXPECT_EQ(v1.source_index, m.source_index);
  EXPECT_EQ(v1.selection, "network");

  // The fuzz corpus's version 2 file was written from docs/maps.md by a separate script, from
  // its version 1 file: both read as the same map, within the grid.
  const std::string corpus = std::string(LHMAP_SOURCE_DIR) + "/tests/fuzz/corpus/lhmap/";
  const LHMapFile one = ReadLHMap(corpus + "twelve.lhmap"),
                  two = ReadLHMap(corpus + "twelve_v2.lhmap");
  ASSERT_EQ(two.points.size(), one.points.size());
  EXPECT_EQ(two.source_index, one.source_index);
  EXPECT_EQ(two.selection, one.selection);
  for (size_t i = 0; i < one.points.size(); ++i) {
    EXPECT_LE((two.points.points[i] - one.points.points[i]).cwiseAbs().maxCoeff(),
              kLHMapStepM / 2 + 1e-5)
        << i;
  }
  // Its version 3 file, written from docs/maps.md by a separate script too: the same grid points.
  const LHMapFile three = ReadLHMap(corpus + "twelve_v3.lhmap");
  EXPECT_TRUE(three.source_index.empty());
  EXPECT_EQ(Sorted(three), Sorted(two));

  LHMapFile bare = m;
  bare.source_index.clear();
  WriteLHMap(dir / "bare.lhmap", bare);
  const LHMapFile read = ReadLHMap(dir / "bare.lhmap");
  EXPECT_EQ(read.points.size(), m.points.size());
  EXPECT_TRUE(read.source_index.empty());
  LHMapFile empty;
  empty.selection = "random";
  WriteLHMap(dir / "empty.lhmap", empty);
  EXPECT_EQ(ReadLHMap(dir / "empty.lhmap").points.size(), 0u);
  // As an edge layer an empty file is an error naming it; a filled one reads as a map.
  try {
    ReadEdgeLayer(dir / "empty.lhmap");
    ADD_FAILURE() << "an empty edge layer was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(dir / "empty.lhmap"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadEdgeLayer(dir / "bare.lhmap").size(), m.points.size());
}

TEST(LHMapFile, BadInputIsNamed) {
  test::TempDir dir;
  const LHMapFile m = SpreadLHMap(40);
  WriteLHMap(dir / "m.lhmap", m);
  const std::string bytes = ReadTextFile(dir / "m.lhmap");
  ExpectEveryCutAndALongerFileRefused(bytes, dir);
  // The header's fields: flags after the selection text, then the grid step.
  const size_t flags_at = FlagsAt(m);
  ExpectFlagsRefused(bytes, flags_at, 7, dir);
  std::string bad = bytes;
  const double zero_step = 0.0;
  std::memcpy(&bad[flags_at + 4], &zero_step, sizeof(zero_step));
  test::WriteText(dir / "step.lhmap", bad);
  EXPECT_THROW(ReadLHMap(dir / "step.lhmap"), FileError);
  // A source index at or past the source map's size.
  LHMapFile past = m;
  past.source_points = past.source_index.back();
  WriteLHMap(dir / "past.lhmap", past);
  EXPECT_THROW(ReadLHMap(dir / "past.lhmap"), FileError);
  test::WriteText(dir / "v3.lhmap", std::string("LHMAP\0v3", 8) + bytes.substr(8));
  EXPECT_THROW(ReadLHMap(dir / "v3.lhmap"), FileError);
  EXPECT_THROW(ReadLHMap(dir / "none.lhmap"), FileError);

  // What cannot be written is refused before anything is.
  LHMapFile twice = m;
  twice.points.points[1] = twice.points.points[0];
  twice.source_index[1] = twice.source_index[0];
  EXPECT_THROW(WriteLHMap(dir / "twice.lhmap", twice), std::invalid_argument);
  LHMapFile twice_apart = m;  // the same source index at points in different tiles
  twice_apart.points.points[2] = Eigen::Vector3f(-400.0f, 0.0f, 800.0f);
  twice_apart.points.points[3] = Eigen::Vector3f(700.0f, 0.0f, -300.0f);
  twice_apart.source_index[3] = twice_apart.source_index[2];
  EXPECT_THROW(WriteLHMap(dir / "twice.lhmap", twice_apart), std::invalid_argument);
  LHMapFile nan = m;
  nan.points.points[3].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(WriteLHMap(dir / "nan.lhmap", nan), std::invalid_argument);
  LHMapFile short_index = m;
  short_index.source_index.pop_back();
  EXPECT_THROW(WriteLHMap(dir / "short.lhmap", short_index), std::invalid_argument);
  EXPECT_THROW(WriteLHMap(dir / "step.lhmap", m, 0.0), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "twice.lhmap"));
}

}  // namespace
}  // namespace lhmap
