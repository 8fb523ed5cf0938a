#include "lhmap/core/lhmap_file.h"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "lhmap/core/io.h"

namespace lhmap {
namespace {

constexpr char kMagicV1[8] = {'L', 'H', 'M', 'A', 'P', '\0', 'v', '1'};
constexpr char kMagicV2[8] = {'L', 'H', 'M', 'A', 'P', '\0', 'v', '2'};
constexpr char kMagicV3[8] = {'L', 'H', 'M', 'A', 'P', '\0', 'v', '3'};
constexpr size_t kV1PointBytes = 20;
constexpr size_t kV2PointBytes = 7;  // uint16 x y z offsets, uint8 intensity
constexpr int kOffsetBits = 16;
constexpr uint32_t kHasSourceIndex = 1;

template <typename T>
void Put(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
T Get(const std::string& in, size_t* pos, const std::string& path) {
  if (*pos + sizeof(T) > in.size()) throw FileError(path + ": truncated LHMap file");
  T value;
  std::memcpy(&value, in.data() + *pos, sizeof(T));
  *pos += sizeof(T);
  return value;
}

void PutVarint(std::string* out, uint64_t v) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

uint64_t GetVarint(const std::string& in, size_t* pos, const std::string& path) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    const uint8_t byte = Get<uint8_t>(in, pos, path);
    v |= static_cast<uint64_t>(byte & 0x7F) << shift;
    if ((byte & 0x80) == 0) return v;
  }
  throw FileError(path + ": a varint of more than 64 bits");
}

// The Morton (Z-order) key of a tile offset: its 16 bits per axis interleaved, x lowest (48 bits).
constexpr int kKeyBits = 3 * kOffsetBits;
uint64_t MortonKey(const std::array<uint16_t, 3>& offset) {
  uint64_t key = 0;
  for (int b = 0; b < kOffsetBits; ++b) {
    for (int a = 0; a < 3; ++a) key |= static_cast<uint64_t>((offset[a] >> b) & 1u) << (3 * b + a);
  }
  return key;
}
std::array<uint16_t, 3> MortonOffset(uint64_t key) {
  std::array<uint16_t, 3> offset = {0, 0, 0};
  for (int b = 0; b < kOffsetBits; ++b) {
    for (int a = 0; a < 3; ++a) {
      offset[a] = static_cast<uint16_t>(offset[a] | (((key >> (3 * b + a)) & 1u) << b));
    }
  }
  return offset;
}

constexpr double kMaxCoordinateM = 1e7;  // beyond it a coordinate is garbage, not a map

bool IsGridStep(double step_m) { return step_m >= kLHMapMinStepM && step_m <= kLHMapMaxStepM; }

// One point on the grid: its tile, its offset in the tile in grid steps, its intensity code.
struct GridPoint {
  std::array<int64_t, 3> tile;
  std::array<uint16_t, 3> offset;
  uint64_t key;  // MortonKey(offset)
  uint8_t intensity;
  uint32_t source_index;
};

// The range the 8-bit intensity codes span.
std::pair<float, float> IntensityRange(const PointMap& points) {
  if (points.intensity.empty()) return {0.0f, 0.0f};
  const auto [lo, hi] = std::minmax_element(points.intensity.begin(), points.intensity.end());
  return {*lo, *hi};
}

void CheckWritable(const LHMapFile& m) {
  if (!m.source_index.empty() && m.source_index.size() != m.points.size()) {
    throw std::invalid_argument("LHMap: " + std::to_string(m.source_index.size()) +
                                " source indices for " + std::to_string(m.points.size()) +
                                " points (one each, or none)");
  }
  if (!m.points.intensity.empty() && m.points.intensity.size() != m.points.size()) {
    throw std::invalid_argument("LHMap: " + std::to_string(m.points.intensity.size()) +
                                " intensities for " + std::to_string(m.points.size()) + " points");
  }
  std::vector<uint32_t> indices = m.source_index;
  std::sort(indices.begin(), indices.end());
  if (const auto twice = std::adjacent_find(indices.begin(), indices.end());
      twice != indices.end()) {
    throw std::invalid_argument("LHMap: source index " + std::to_string(*twice) + " appears twice");
  }
  for (size_t i = 0; i < m.points.size(); ++i) {
    const bool finite_intensity =
        m.points.intensity.empty() || std::isfinite(m.points.intensity[i]);
    if (!m.points.points[i].allFinite() || !finite_intensity ||
        m.points.points[i].cwiseAbs().maxCoeff() > kMaxCoordinateM) {
      throw std::invalid_argument("LHMap: point " + std::to_string(i) +
                                  " has a non-finite value or a coordinate beyond 1e7 m");
    }
  }
}

// The points on the grid of `step` metres, sorted by tile and, within one, by source index (v2)
// or by Morton key (v3, no source indices).
std::vector<GridPoint> ToGrid(const LHMapFile& m, double step, std::pair<float, float> range) {
  const auto [i_min, i_max] = range;
  std::vector<GridPoint> grid(m.points.size());
  for (size_t i = 0; i < grid.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const int64_t steps = std::llround(static_cast<double>(m.points.points[i][a]) / step);
      grid[i].tile[a] = steps >> kOffsetBits;  // floor division, also below zero
      grid[i].offset[a] = static_cast<uint16_t>(steps & ((int64_t{1} << kOffsetBits) - 1));
    }
    grid[i].key = MortonKey(grid[i].offset);
    const float intensity = m.points.intensity.empty() ? 0.0f : m.points.intensity[i];
    const float unit = i_max > i_min ? (intensity - i_min) / (i_max - i_min) : 0.0f;
    grid[i].intensity = static_cast<uint8_t>(std::lround(std::clamp(unit, 0.0f, 1.0f) * 255.0f));
    grid[i].source_index = m.source_index.empty() ? 0u : m.source_index[i];
  }
  const bool by_key = m.source_index.empty();
  std::stable_sort(grid.begin(), grid.end(), [by_key](const GridPoint& a, const GridPoint& b) {
    const uint64_t ka = by_key ? a.key : a.source_index, kb = by_key ? b.key : b.source_index;
    return std::tie(a.tile, ka) < std::tie(b.tile, kb);
  });
  return grid;
}

// Per tile: int32 tile x y z, uint64 count, then v2: the points and their source indices; v3: the
// points' Morton keys as varints (the first, then each gap), then their intensities.
void PutTiles(const std::vector<GridPoint>& grid, bool v3, std::string* out) {
  for (size_t begin = 0, end = 0; begin < grid.size(); begin = end) {
    while (end < grid.size() && grid[end].tile == grid[begin].tile) ++end;
    for (int64_t c : grid[begin].tile) Put<int32_t>(out, static_cast<int32_t>(c));
    Put<uint64_t>(out, end - begin);
    if (v3) {
      for (size_t k = begin; k < end; ++k) {  // sorted by key (ToGrid)
        PutVarint(out, k == begin ? grid[k].key : grid[k].key - grid[k - 1].key);
      }
      for (size_t k = begin; k < end; ++k) Put<uint8_t>(out, grid[k].intensity);
      continue;
    }
    for (size_t k = begin; k < end; ++k) {
      for (uint16_t o : grid[k].offset) Put<uint16_t>(out, o);
      Put<uint8_t>(out, grid[k].intensity);
    }
    for (size_t k = begin; k < end; ++k) {  // unique (CheckWritable), so increasing
      PutVarint(out, k == begin ? grid[k].source_index
                                : grid[k].source_index - grid[k - 1].source_index - 1);
    }
  }
}

size_t TileCount(const std::vector<GridPoint>& grid) {
  size_t tiles = 0;
  for (size_t k = 0; k < grid.size(); ++k) tiles += k == 0 || grid[k].tile != grid[k - 1].tile;
  return tiles;
}

// v1: float32 x y z intensity and uint32 source index per point.
void ReadV1Points(const std::string& in, size_t pos, uint64_t n, const std::string& path,
                  LHMapFile* m) {
  if (n > in.size() / kV1PointBytes || in.size() - pos != n * kV1PointBytes) {
    throw FileError(path + ": truncated LHMap file: header says " + std::to_string(n) +
                    " points, the data holds " + std::to_string((in.size() - pos) / kV1PointBytes));
  }
  for (uint64_t i = 0; i < n; ++i) {
    const float x = Get<float>(in, &pos, path), y = Get<float>(in, &pos, path),
                z = Get<float>(in, &pos, path), intensity = Get<float>(in, &pos, path);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      throw FileError(path + ": point " + std::to_string(i) + " has a NaN or infinite coordinate");
    }
    m->points.points.emplace_back(x, y, z);
    m->points.intensity.push_back(intensity);
    m->source_index.push_back(Get<uint32_t>(in, &pos, path));
  }
}

// Reorders the points (and intensities) by source index: make-lhmap's order.
void SortBySourceIndex(LHMapFile* m) {
  std::vector<size_t> order(m->points.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return m->source_index[a] < m->source_index[b]; });
  LHMapFile sorted;
  for (size_t i : order) {
    sorted.points.points.push_back(m->points.points[i]);
    sorted.points.intensity.push_back(m->points.intensity[i]);
    sorted.source_index.push_back(m->source_index[i]);
  }
  m->points = std::move(sorted.points);
  m->source_index = std::move(sorted.source_index);
}

// A grid point's position in the map frame: (tile * 65536 + offset) * step per axis.
Eigen::Vector3f GridPosition(const std::array<int64_t, 3>& tile,
                             const std::array<uint16_t, 3>& offset, double step) {
  Eigen::Vector3f p;
  for (int a = 0; a < 3; ++a) {
    const int64_t steps = tile[a] * (int64_t{1} << kOffsetBits) + offset[a];
    p[a] = static_cast<float>(static_cast<double>(steps) * step);
  }
  return p;
}

// An 8-bit intensity code back on its range.
float DecodeIntensity(std::pair<float, float> range, uint8_t code) {
  return range.first + (range.second - range.first) * (static_cast<float>(code) / 255.0f);
}

// One tile of a v2 file: its points onto `m`, `remaining` the points the header still promises.
void ReadV2Tile(const std::string& in, size_t* pos, double step, std::pair<float, float> range,
                bool indexed, uint64_t remaining, const std::string& path, LHMapFile* m) {
  std::array<int64_t, 3> tile;
  for (int64_t& c : tile) c = Get<int32_t>(in, pos, path);
  const uint64_t count = Get<uint64_t>(in, pos, path);
  if (count == 0 || count > remaining) {
    throw FileError(path + ": a tile holds " + std::to_string(count) + " points where the header " +
                    "leaves " + std::to_string(remaining));
  }
  if (count > (in.size() - *pos) / kV2PointBytes) throw FileError(path + ": truncated LHMap file");
  for (uint64_t k = 0; k < count; ++k) {
    std::array<uint16_t, 3> offset;
    for (uint16_t& o : offset) o = Get<uint16_t>(in, pos, path);
    m->points.points.push_back(GridPosition(tile, offset, step));
    m->points.intensity.push_back(DecodeIntensity(range, Get<uint8_t>(in, pos, path)));
  }
  const uint64_t limit = std::min<uint64_t>(m->source_points, uint64_t{UINT32_MAX} + 1);
  for (uint64_t k = 0, index = 0; indexed && k < count; ++k) {
    const uint64_t delta = GetVarint(in, pos, path);
    // The first of a tile as it is, then the gaps less one; each below the source map's size.
    const uint64_t room = k == 0 ? limit : limit - index - 1;
    if (delta >= room) {
      throw FileError(path + ": a source index is past the " + std::to_string(m->source_points) +
                      " source points");
    }
    index = k == 0 ? delta : index + delta + 1;
    m->source_index.push_back(static_cast<uint32_t>(index));
  }
}

// One tile of a v3 file: its points' Morton keys, then their intensities.
void ReadV3Tile(const std::string& in, size_t* pos, double step, std::pair<float, float> range,
                uint64_t remaining, const std::string& path, LHMapFile* m) {
  std::array<int64_t, 3> tile;
  for (int64_t& c : tile) c = Get<int32_t>(in, pos, path);
  const uint64_t count = Get<uint64_t>(in, pos, path);
  // Each point takes at least one byte of key and one of intensity.
  if (count == 0 || count > remaining || count > (in.size() - *pos) / 2) {
    throw FileError(path + ": a tile holds " + std::to_string(count) + " points where the header " +
                    "leaves " + std::to_string(remaining) + " (or the file is truncated)");
  }
  constexpr uint64_t kKeyLimit = uint64_t{1} << kKeyBits;
  for (uint64_t k = 0, key = 0; k < count; ++k) {
    const uint64_t delta = GetVarint(in, pos, path);
    if (delta >= kKeyLimit - key) {
      throw FileError(path + ": a point's grid key is past the tile (" + std::to_string(kKeyBits) +
                      " bits)");
    }
    key += delta;
    m->points.points.push_back(GridPosition(tile, MortonOffset(key), step));
  }
  if (count > in.size() - *pos) throw FileError(path + ": truncated LHMap file");
  for (uint64_t k = 0; k < count; ++k) {
    m->points.intensity.push_back(DecodeIntensity(range, Get<uint8_t>(in, pos, path)));
  }
}

// v2 and v3: the grid, then its tiles (docs/maps.md, "LHMap files").
void ReadTiles(const std::string& in, size_t pos, uint64_t n, bool v3, const std::string& path,
               LHMapFile* m) {
  const uint32_t flags = Get<uint32_t>(in, &pos, path);
  const double step = Get<double>(in, &pos, path);
  const float i_min = Get<float>(in, &pos, path), i_max = Get<float>(in, &pos, path);
  const uint64_t tiles = Get<uint64_t>(in, &pos, path);
  if ((flags & ~(v3 ? 0u : kHasSourceIndex)) != 0) {
    throw FileError(path + ": unknown LHMap flags " + std::to_string(flags));
  }
  if (!IsGridStep(step) || !std::isfinite(i_min) || !std::isfinite(i_max) || i_min > i_max) {
    throw FileError(path + ": bad LHMap grid: step " + std::to_string(step) + " m (want " +
                    std::to_string(kLHMapMinStepM) + " to " + std::to_string(kLHMapMaxStepM) +
                    "), intensities " + std::to_string(i_min) + " to " + std::to_string(i_max));
  }
  if (n > in.size() / (v3 ? 2 : kV2PointBytes) || tiles > n || (n > 0 && tiles == 0)) {
    throw FileError(path + ": truncated LHMap file: header says " + std::to_string(n) +
                    " points in " + std::to_string(tiles) + " tiles");
  }
  const bool indexed = (flags & kHasSourceIndex) != 0;
  m->points.points.reserve(n);
  m->points.intensity.reserve(n);
  for (uint64_t t = 0; t < tiles; ++t) {
    const uint64_t remaining = n - m->points.size();
    if (v3) {
      ReadV3Tile(in, &pos, step, {i_min, i_max}, remaining, path, m);
    } else {
      ReadV2Tile(in, &pos, step, {i_min, i_max}, indexed, remaining, path, m);
    }
  }
  if (m->points.size() != n || pos != in.size()) {
    throw FileError(path + ": the LHMap file's tiles hold " + std::to_string(m->points.size()) +
                    " points and leave " + std::to_string(in.size() - pos) +
                    " bytes; the header says " + std::to_string(n) + " points");
  }
  if (indexed) SortBySourceIndex(m);
}

}  // namespace

void WriteLHMap(const std::string& path, const LHMapFile& m, double step_m) {
  if (!IsGridStep(step_m)) {
    throw std::invalid_argument("LHMap grid step " + std::to_string(step_m) + " m: want " +
                                std::to_string(kLHMapMinStepM) + " to " +
                                std::to_string(kLHMapMaxStepM));
  }
  CheckWritable(m);
  const bool indexed = !m.source_index.empty();
  const std::pair<float, float> range = IntensityRange(m.points);
  const std::vector<GridPoint> grid = ToGrid(m, step_m, range);
  std::string out(indexed ? kMagicV2 : kMagicV3, sizeof(kMagicV2));
  Put<uint64_t>(&out, m.points.size());
  Put<uint64_t>(&out, m.source_points);
  Put<uint32_t>(&out, m.points_per_frame);
  Put<uint32_t>(&out, static_cast<uint32_t>(m.selection.size()));
  out += m.selection;
  Put<uint32_t>(&out, indexed ? kHasSourceIndex : 0u);
  Put<double>(&out, step_m);
  Put<float>(&out, range.first);
  Put<float>(&out, range.second);
  Put<uint64_t>(&out, TileCount(grid));
  PutTiles(grid, !indexed, &out);
  WriteTextFileAtomically(path, out);
}

LHMapFile ReadLHMap(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw FileError(path + ": LHMap file not found");
  const std::string in = ReadTextFile(path);
  const bool v1 = in.size() >= sizeof(kMagicV1) && std::memcmp(in.data(), kMagicV1, 8) == 0;
  const bool v2 = in.size() >= sizeof(kMagicV2) && std::memcmp(in.data(), kMagicV2, 8) == 0;
  const bool v3 = in.size() >= sizeof(kMagicV3) && std::memcmp(in.data(), kMagicV3, 8) == 0;
  if (!v1 && !v2 && !v3) {
    throw FileError(path + ": not an LHMap file (no LHMAP v1, v2 or v3 header)");
  }
  size_t pos = sizeof(kMagicV2);
  LHMapFile m;
  const uint64_t n = Get<uint64_t>(in, &pos, path);
  m.source_points = Get<uint64_t>(in, &pos, path);
  m.points_per_frame = Get<uint32_t>(in, &pos, path);
  const uint32_t text = Get<uint32_t>(in, &pos, path);
  if (text > in.size() - pos) throw FileError(path + ": truncated LHMap file");
  m.selection = in.substr(pos, text);
  pos += text;
  if (v1) {
    ReadV1Points(in, pos, n, path, &m);
  } else {
    ReadTiles(in, pos, n, v3, path, &m);
  }
  return m;
}

PointMap ReadLocalizationMap(const std::string& path) {
  const std::string suffix = ".lhmap";
  const bool lhmap = path.size() >= suffix.size() &&
                     path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  return lhmap ? ReadLHMap(path).points : ReadPcd(path);
}

PointMap ReadEdgeLayer(const std::string& path) {
  PointMap layer = ReadLocalizationMap(path);
  if (layer.size() == 0) {
    throw FileError(path +
                    ": the edge layer holds no points (a map without LiDAR intensity has no "
                    "reflectance edges)");
  }
  return layer;
}

}  // namespace lhmap
