// The LHMap file (docs/maps.md, "LHMap files"): the points an LHMap keeps, with the index of each
// in the map it came from.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lhmap/core/point_map.h"

namespace lhmap {

struct LHMapFile {
  PointMap points;                     // map frame
  std::vector<uint32_t> source_index;  // index of each point in the source map
  uint64_t source_points = 0;          // size of the source map
  uint32_t points_per_frame = 0;       // N
  std::string selection;               // "network" or "random"
};

/// Little-endian binary: "LHMAP\0v1" (8 bytes), uint64 point count, uint64 source points, uint32
/// points per frame, uint32 selection length, the selection text, then per point float32 x y z
/// intensity and uint32 source index (20 bytes). Written atomically.
void WriteLHMap(const std::string& path, const LHMapFile& lhmap);
/// Throws FileError naming the file for a missing, foreign or truncated file.
LHMapFile ReadLHMap(const std::string& path);

/// The map a localizer projects: an LHMap file (.lhmap) or a PCD (a full voxel map or the LHMap's
/// PCD), told apart by the extension. Throws FileError naming the file.
PointMap ReadLocalizationMap(const std::string& path);

}  // namespace lhmap
