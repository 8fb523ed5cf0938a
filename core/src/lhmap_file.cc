#include "lhmap/core/lhmap_file.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "lhmap/core/io.h"

namespace lhmap {
namespace {

constexpr char kMagic[8] = {'L', 'H', 'M', 'A', 'P', '\0', 'v', '1'};
constexpr size_t kPointBytes = 20;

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

}  // namespace

void WriteLHMap(const std::string& path, const LHMapFile& m) {
  std::string out(kMagic, sizeof(kMagic));
  Put<uint64_t>(&out, m.points.size());
  Put<uint64_t>(&out, m.source_points);
  Put<uint32_t>(&out, m.points_per_frame);
  Put<uint32_t>(&out, static_cast<uint32_t>(m.selection.size()));
  out += m.selection;
  for (size_t i = 0; i < m.points.size(); ++i) {
    Put<float>(&out, m.points.points[i].x());
    Put<float>(&out, m.points.points[i].y());
    Put<float>(&out, m.points.points[i].z());
    Put<float>(&out, i < m.points.intensity.size() ? m.points.intensity[i] : 0.0f);
    Put<uint32_t>(&out, i < m.source_index.size() ? m.source_index[i] : 0u);
  }
  WriteTextFileAtomically(path, out);
}

LHMapFile ReadLHMap(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw FileError(path + ": LHMap file not found");
  const std::string in = ReadTextFile(path);
  if (in.size() < sizeof(kMagic) || std::memcmp(in.data(), kMagic, sizeof(kMagic)) != 0) {
    throw FileError(path + ": not an LHMap file (no LHMAP v1 header)");
  }
  size_t pos = sizeof(kMagic);
  LHMapFile m;
  const uint64_t n = Get<uint64_t>(in, &pos, path);
  m.source_points = Get<uint64_t>(in, &pos, path);
  m.points_per_frame = Get<uint32_t>(in, &pos, path);
  const uint32_t text = Get<uint32_t>(in, &pos, path);
  if (pos + text > in.size()) throw FileError(path + ": truncated LHMap file");
  m.selection = in.substr(pos, text);
  pos += text;
  if (in.size() - pos != n * kPointBytes) {
    throw FileError(path + ": truncated LHMap file: header says " + std::to_string(n) +
                    " points, the data holds " + std::to_string((in.size() - pos) / kPointBytes));
  }
  for (uint64_t i = 0; i < n; ++i) {
    const float x = Get<float>(in, &pos, path), y = Get<float>(in, &pos, path),
                z = Get<float>(in, &pos, path), intensity = Get<float>(in, &pos, path);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      throw FileError(path + ": point " + std::to_string(i) + " has a NaN or infinite coordinate");
    }
    m.points.points.emplace_back(x, y, z);
    m.points.intensity.push_back(intensity);
    m.source_index.push_back(Get<uint32_t>(in, &pos, path));
  }
  return m;
}

PointMap ReadLocalizationMap(const std::string& path) {
  const std::string suffix = ".lhmap";
  const bool lhmap = path.size() >= suffix.size() &&
                     path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  return lhmap ? ReadLHMap(path).points : ReadPcd(path);
}

}  // namespace lhmap
