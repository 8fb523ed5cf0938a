// PCD files (the Point Cloud Library's format), read and written without PCL: PCL's own reader
// crashes on malformed files, and ours must name the problem instead.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "lhmap/core/io.h"
#include "lhmap/core/point_map.h"

namespace lhmap {
namespace {

// Largest SIZE/COUNT value accepted in a header, and LZF's largest expansion factor.
constexpr long kMaxFieldCount = 1 << 16;
constexpr size_t kMaxLzfRatio = 88;

struct Field {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  size_t offset = 0;
};

double ReadValue(const char* p, const Field& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'U':
      if (f.size == 1) return *reinterpret_cast<const uint8_t*>(p);
      if (f.size == 2) {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      } else {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
    default:
      if (f.size == 1) return *reinterpret_cast<const int8_t*>(p);
      if (f.size == 2) {
        int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      } else {
        int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
  }
}

// LZF decompression (PCD's binary_compressed); false on corrupt input.
bool LzfDecompress(const uint8_t* in, size_t in_size, uint8_t* out, size_t out_size) {
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const size_t n = ctrl + 1;
      if (ip + n > in_size || op + n > out_size) return false;
      std::memcpy(out + op, in + ip, n);
      ip += n;
      op += n;
    } else {  // back reference
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      len += 2;
      if (ip >= in_size) return false;
      const size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      if (back > op || op + len > out_size) return false;
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  return op == out_size;
}

}  // namespace

void WritePcd(const std::string& path, const PointMap& map) {
  std::ostringstream header;
  header << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
         << "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH " << map.size() << "\nHEIGHT 1\n"
         << "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << map.size() << "\nDATA binary\n";
  std::vector<float> data(4 * map.size());
  for (size_t i = 0; i < map.size(); ++i) {
    data[4 * i] = map.points[i].x();
    data[4 * i + 1] = map.points[i].y();
    data[4 * i + 2] = map.points[i].z();
    data[4 * i + 3] = i < map.intensity.size() ? map.intensity[i] : 0.0f;
  }
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    const std::string h = header.str();
    out.write(h.data(), static_cast<std::streamsize>(h.size()));
    out.write(reinterpret_cast<const char*>(data.data()),
              static_cast<std::streamsize>(data.size() * sizeof(float)));
    if (!out) throw FileError(path + ": write failed");
  });
}

PointMap ReadPcd(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw FileError(path + ": map file not found");
  const std::string bytes = ReadTextFile(path);
  std::vector<Field> fields;
  size_t points = 0, width = 0, height = 1, pos = 0, line_no = 0;
  bool have_points = false;
  std::string data_kind;
  auto fail = [&](const std::string& what) {
    throw FileError(path + ":" + std::to_string(line_no) + ": " + what);
  };
  // Header: one keyword per line, up to DATA.
  while (data_kind.empty()) {
    if (pos >= bytes.size()) fail("PCD header ends without a DATA line");
    const size_t eol = bytes.find('\n', pos);
    std::string line = bytes.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
    pos = eol == std::string::npos ? bytes.size() : eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    std::string key;
    is >> key;
    std::vector<std::string> values;
    for (std::string v; is >> v;) values.push_back(v);
    auto numbers = [&](const std::string& what) {
      std::vector<int> out;
      for (const auto& v : values) {
        char* end = nullptr;
        const long n = std::strtol(v.c_str(), &end, 10);
        if (*end != '\0' || n < 0 || n > kMaxFieldCount) {
          fail(what + " must be integers from 0 to " + std::to_string(kMaxFieldCount));
        }
        out.push_back(static_cast<int>(n));
      }
      if (out.size() != fields.size()) fail(what + " needs one value per field");
      return out;
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") {
      fields.clear();
      for (const auto& v : values) fields.push_back(Field{v});
    } else if (key == "SIZE") {
      const auto n = numbers("SIZE");
      for (size_t k = 0; k < n.size(); ++k) {
        if (n[k] != 1 && n[k] != 2 && n[k] != 4 && n[k] != 8) fail("SIZE must be 1, 2, 4 or 8");
        fields[k].size = n[k];
      }
    } else if (key == "TYPE") {
      if (values.size() != fields.size()) fail("TYPE needs one value per field");
      for (size_t k = 0; k < values.size(); ++k) {
        if (values[k] != "F" && values[k] != "U" && values[k] != "I")
          fail("TYPE must be F, U or I");
        fields[k].type = values[k][0];
      }
    } else if (key == "COUNT") {
      const auto n = numbers("COUNT");
      for (size_t k = 0; k < n.size(); ++k) fields[k].count = std::max(1, n[k]);
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      char* end = nullptr;
      const long long n = values.size() == 1 ? std::strtoll(values[0].c_str(), &end, 10) : -1;
      if (values.size() != 1 || *end != '\0' || n < 0 || n > (1ll << 34)) {
        fail(key + " must be one non-negative integer");
      }
      (key == "WIDTH" ? width : key == "HEIGHT" ? height : points) = static_cast<size_t>(n);
      have_points |= key == "POINTS";
    } else if (key == "DATA") {
      if (values.size() != 1) fail("DATA must be ascii, binary or binary_compressed");
      data_kind = values[0];
    } else {
      fail("unknown PCD header line '" + line + "'");
    }
  }
  if (!have_points) points = width * height;
  size_t point_size = 0;
  int ix = -1, iy = -1, iz = -1, ii = -1;
  for (size_t k = 0; k < fields.size(); ++k) {
    Field& f = fields[k];
    if (f.type == 'F' && f.size != 4 && f.size != 8) fail("float fields must have SIZE 4 or 8");
    f.offset = point_size;
    point_size += static_cast<size_t>(f.size) * static_cast<size_t>(f.count);
    if (f.name == "x") ix = static_cast<int>(k);
    if (f.name == "y") iy = static_cast<int>(k);
    if (f.name == "z") iz = static_cast<int>(k);
    if (f.name == "intensity") ii = static_cast<int>(k);
  }
  if (ix < 0 || iy < 0 || iz < 0) throw FileError(path + ": PCD has no x y z fields");

  // Reserve no more than the data can hold: a header may claim any number of points (an ASCII
  // point takes at least two characters per field, a binary one point_size bytes).
  const size_t data_bytes = bytes.size() - pos;
  const size_t min_point_bytes = data_kind == "ascii" ? 2 * fields.size() : point_size;
  PointMap map;
  map.points.reserve(std::min(points, data_bytes / std::max<size_t>(1, min_point_bytes)));
  map.intensity.reserve(map.points.capacity());
  auto add = [&](const Eigen::Vector3d& p, double intensity) {
    if (!p.allFinite()) {
      throw FileError(path + ": point " + std::to_string(map.points.size()) +
                      " has a NaN or infinite coordinate");
    }
    map.points.push_back(p.cast<float>());
    map.intensity.push_back(static_cast<float>(intensity));
  };
  if (data_kind == "ascii") {
    std::istringstream is(bytes.substr(pos));
    std::string line;
    std::vector<double> v;
    while (map.points.size() < points && std::getline(is, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      if (!ParseNumbers(line, &v) || v.size() < fields.size()) fail("malformed point line");
      // With COUNT 1 everywhere (what PCL writes for x y z), value k is field k.
      add({v[ix], v[iy], v[iz]}, ii >= 0 ? v[ii] : 0.0);
    }
    if (map.points.size() != points) {
      throw FileError(path + ": header says " + std::to_string(points) + " points, file has " +
                      std::to_string(map.points.size()));
    }
  } else if (data_kind == "binary" || data_kind == "binary_compressed") {
    std::string raw;
    if (data_kind == "binary") {
      raw = bytes.substr(pos);
      if (raw.size() < points * point_size) {
        throw FileError(path + ": truncated: " + std::to_string(points) + " points of " +
                        std::to_string(point_size) + " bytes need " +
                        std::to_string(points * point_size) + " bytes of data, file has " +
                        std::to_string(raw.size()));
      }
      for (size_t i = 0; i < points; ++i) {
        const char* base = raw.data() + i * point_size;
        add({ReadValue(base + fields[ix].offset, fields[ix]),
             ReadValue(base + fields[iy].offset, fields[iy]),
             ReadValue(base + fields[iz].offset, fields[iz])},
            ii >= 0 ? ReadValue(base + fields[ii].offset, fields[ii]) : 0.0);
      }
    } else {
      // binary_compressed: uint32 compressed size, uint32 size, then LZF data laid out field by
      // field (all x, then all y, ...).
      if (bytes.size() < pos + 8) throw FileError(path + ": truncated compressed data");
      uint32_t csize, usize;
      std::memcpy(&csize, bytes.data() + pos, 4);
      std::memcpy(&usize, bytes.data() + pos + 4, 4);
      if (bytes.size() < pos + 8 + csize || usize != points * point_size) {
        throw FileError(path + ": compressed data sizes do not match the header");
      }
      // LZF expands at most 264 bytes from a 3-byte back reference; refuse larger claims before
      // allocating them.
      if (usize > kMaxLzfRatio * static_cast<size_t>(csize)) {
        throw FileError(path + ": compressed data claims " + std::to_string(usize) +
                        " bytes from " + std::to_string(csize) + ", more than LZF can expand to");
      }
      raw.resize(usize);
      if (usize > 0 && !LzfDecompress(reinterpret_cast<const uint8_t*>(bytes.data() + pos + 8),
                                      csize, reinterpret_cast<uint8_t*>(raw.data()), usize)) {
        throw FileError(path + ": corrupt compressed data");
      }
      auto value = [&](int k, size_t i) {
        const Field& f = fields[k];
        return ReadValue(raw.data() + f.offset * points + i * f.size * f.count, f);
      };
      for (size_t i = 0; i < points; ++i) {
        add({value(ix, i), value(iy, i), value(iz, i)}, ii >= 0 ? value(ii, i) : 0.0);
      }
    }
  } else {
    fail("DATA must be ascii, binary or binary_compressed, got '" + data_kind + "'");
  }
  return map;
}

}  // namespace lhmap
