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
  std::string selection;               // "network", "random" or "edges" (an edge layer)
};

/// The grid a written LHMap's coordinates are rounded to: 5 mm (at most 2.5 mm off per axis, far
/// below a LiDAR's noise), and the steps a file may use.
inline constexpr double kLHMapStepM = 0.005;
inline constexpr double kLHMapMinStepM = 1e-4, kLHMapMaxStepM = 1.0;

/// Little-endian binary (docs/maps.md, "LHMap files"); with source indices version 2: "LHMAP\0v2",
/// uint64 point count, uint64 source points, uint32 points per frame, uint32 selection length, the
/// selection text, uint32 flags (1: source indices stored), float64 grid step (m), float32
/// intensity min and max, uint64 tile count; per tile (65536 steps a side) int32 tile x y z, uint64
/// point count, per point uint16 x y z offsets in steps and uint8 intensity (7 bytes), then the
/// tile's ascending source indices as LEB128 varints (the first, then each gap less one).
/// Coordinates are rounded to the grid and intensities to 256 levels over their range. Without
/// source indices version 3 ("LHMAP\0v3", the same header with flags 0): per tile the points'
/// 48-bit Morton keys of their offsets, sorted, as LEB128 varints of the gaps, then their uint8
/// intensities (about half the bytes; the points in key order). Written atomically; throws
/// std::invalid_argument for non-finite points, duplicate source indices or a bad step.
void WriteLHMap(const std::string& path, const LHMapFile& lhmap, double step_m = kLHMapStepM);
/// Reads versions 2 and 3 and the earlier version 1 (float32 x y z intensity and uint32 source
/// index per point). Points with source indices come back in source-index order (make-lhmap's),
/// version 3's in key order.
/// Throws FileError naming the file for a missing, foreign or truncated file.
LHMapFile ReadLHMap(const std::string& path);

/// The map a localizer projects: an LHMap file (.lhmap) or a PCD (a full voxel map or the LHMap's
/// PCD), told apart by the extension. Throws FileError naming the file.
PointMap ReadLocalizationMap(const std::string& path);
/// An edge layer (or any map) for the edge alignment, as ReadLocalizationMap reads it; one without
/// points is a FileError naming the file.
PointMap ReadEdgeLayer(const std::string& path);

}  // namespace lhmap
