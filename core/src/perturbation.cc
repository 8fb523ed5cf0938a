#include "lhmap/core/perturbation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "lhmap/core/io.h"
#include "lhmap/core/random.h"

namespace lhmap {

Rigid3d SamplePerturbation(std::mt19937_64& rng, double max_t_m, double max_r_deg,
                           double vertical_cap_m) {
  // One draw per statement, in the order g++ evaluated them when they were the arguments of two
  // constructors (right to left): every perturbation file written before keeps its values.
  const double k = M_PI / 180.0;
  const double rz = UniformReal(rng, -max_r_deg, max_r_deg) * k;
  const double ry = UniformReal(rng, -max_r_deg, max_r_deg) * k;
  const double rx = UniformReal(rng, -max_r_deg, max_r_deg) * k;
  const double tz = UniformReal(rng, -max_t_m, max_t_m);
  const double ty = UniformReal(rng, -std::min(max_t_m, vertical_cap_m), max_t_m);
  const double tx = UniformReal(rng, -max_t_m, max_t_m);
  return Rigid3d::FromEulerXYZ(Eigen::Vector3d(rx, ry, rz), Eigen::Vector3d(tx, ty, tz));
}

void ParsePerturbation(const std::string& text, double* max_t_m, double* max_r_deg) {
  std::vector<double> v;
  if (!ParseCommaSeparatedNumbers(text, &v) || v.size() != 2 || !(v[0] >= 0) || !(v[1] >= 0) ||
      !std::isfinite(v[0]) || !std::isfinite(v[1])) {
    throw std::invalid_argument(
        "--perturb '" + text + "': expected T_M,R_DEG with two non-negative numbers, e.g. 0.3,1.5");
  }
  *max_t_m = v[0];
  *max_r_deg = v[1];
}

namespace {
constexpr char kPerturbationHeader[] = "frame,tx_m,ty_m,tz_m,qx,qy,qz,qw";
}  // namespace

std::vector<size_t> SelectFrames(size_t size, int first, int count, int step) {
  if (first < 0 || step < 1) {
    throw std::invalid_argument("frames: first must be >= 0 and step >= 1");
  }
  std::vector<size_t> frames;
  for (size_t f = first; f < size && (count < 0 || static_cast<int>(frames.size()) < count);
       f += step) {
    frames.push_back(f);
  }
  if (frames.empty()) {
    throw std::invalid_argument("no frames selected: first " + std::to_string(first) +
                                " of a sequence with " + std::to_string(size) + " frames");
  }
  return frames;
}

std::vector<FramePerturbation> SamplePerturbations(const std::vector<size_t>& frames, uint64_t seed,
                                                   double max_t_m, double max_r_deg) {
  std::mt19937_64 rng(seed);
  std::vector<FramePerturbation> out;
  out.reserve(frames.size());
  for (size_t f : frames) out.push_back({f, SamplePerturbation(rng, max_t_m, max_r_deg)});
  return out;
}

void WritePerturbations(const std::string& path, const std::vector<FramePerturbation>& list,
                        const std::string& comment) {
  std::string text;
  for (const std::string& line : SplitLines(comment)) text += "# " + line + "\n";
  text += std::string(kPerturbationHeader) + "\n";
  char buf[512];
  for (const FramePerturbation& p : list) {
    const Eigen::Quaterniond& q = p.delta.rotation;
    const Eigen::Vector3d& t = p.delta.translation;
    std::snprintf(buf, sizeof(buf), "%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", p.frame,
                  t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    text += buf;
  }
  WriteTextFileAtomically(path, text);
}

Rigid3d DeltaFromCmrnetRow(const Eigen::Vector3d& t, const Eigen::Vector3d& euler_xyz_rad) {
  // CMRNet (DatasetVisibilityKitti.py, utils.py): H = [Euler(rx, ry, rz, 'XYZ') | t], and the
  // local map's points, stored as (z, x, y) of camera 2, are moved by inverse(H). In camera
  // coordinates that is delta = P^T * inverse(H) * P with P: camera -> (z, x, y).
  Eigen::Matrix3d p;
  p << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Rigid3d stored_from_cam(Eigen::Quaterniond(p), Eigen::Vector3d::Zero());
  const Rigid3d h = Rigid3d::FromEulerXYZ(euler_xyz_rad, t);
  return stored_from_cam.Inverse() * h.Inverse() * stored_from_cam;
}

namespace {

constexpr char kCmrnetHeader[] = "id,tx,ty,tz,rx,ry,rz";

// The numbers of a data line, each finite, or a FileError naming `where`.
std::vector<double> ParseRow(const std::string& line, size_t count, const std::string& fields,
                             const std::string& where) {
  std::vector<double> v;
  if (!ParseCommaSeparatedNumbers(line, &v) || v.size() != count) {
    throw FileError(where + "expected " + std::to_string(count) + " comma-separated numbers (" +
                    fields + ")");
  }
  for (double x : v) {
    if (!std::isfinite(x)) throw FileError(where + "a number is not finite");
  }
  if (v[0] < 0 || v[0] != std::floor(v[0]) || v[0] > 1e9) {
    throw FileError(where + "the frame must be a non-negative integer");
  }
  return v;
}

FramePerturbation LhmapRow(const std::vector<double>& v, const std::string& where) {
  const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
  if (std::abs(q.norm() - 1.0) > 1e-6) {
    throw FileError(where + "the quaternion (qx,qy,qz,qw) is not of unit norm");
  }
  return {static_cast<size_t>(v[0]), Rigid3d(q, Eigen::Vector3d(v[1], v[2], v[3]))};
}

FramePerturbation CmrnetRow(const std::vector<double>& v) {
  return {static_cast<size_t>(v[0]),
          DeltaFromCmrnetRow(Eigen::Vector3d(v[1], v[2], v[3]), Eigen::Vector3d(v[4], v[5], v[6]))};
}

}  // namespace

std::vector<FramePerturbation> ReadPerturbations(const std::string& path) {
  const std::vector<std::string> lines = SplitLines(ReadTextFile(path));
  std::vector<FramePerturbation> out;
  std::set<size_t> seen;
  std::string header;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string where = path + ":" + std::to_string(i + 1) + ": ";
    const std::string& line = lines[i];
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      if (line != kPerturbationHeader && line != kCmrnetHeader) {
        throw FileError(where + "expected the header '" + kPerturbationHeader + "' (lhmap) or '" +
                        kCmrnetHeader + "' (CMRNet's test_RT), got '" + line.substr(0, 80) + "'");
      }
      header = line;
      continue;
    }
    const FramePerturbation p =
        header == kCmrnetHeader
            ? CmrnetRow(ParseRow(line, 7, "id,tx,ty,tz,rx,ry,rz", where))
            : LhmapRow(ParseRow(line, 8, "frame,tx,ty,tz,qx,qy,qz,qw", where), where);
    if (!seen.insert(p.frame).second) {
      throw FileError(where + "frame " + std::to_string(p.frame) + " appears twice");
    }
    out.push_back(p);
  }
  if (header.empty()) {
    throw FileError(path + ": no header line '" + kPerturbationHeader + "' or '" + kCmrnetHeader +
                    "' found");
  }
  return out;
}

}  // namespace lhmap
