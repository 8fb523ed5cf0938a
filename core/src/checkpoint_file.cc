#include "lhmap/core/checkpoint_file.h"

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <utility>

#include "lhmap/core/io.h"

namespace lhmap {
namespace {

// First line of every checkpoint; the version names the header layout, not the network.
constexpr char kMagicLine[] = "lhmap-checkpoint 1";
// The header ends at the checksum line well before this many bytes.
constexpr size_t kMaxHeaderBytes = 64 * 1024;

std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

std::string HeaderText(const CheckpointHeader& h, size_t payload_bytes) {
  auto check = [](const char* key, const std::string& value) {
    if (value.find_first_of("\r\n") != std::string::npos) {
      throw std::invalid_argument(std::string("checkpoint header value '") + key +
                                  "' must not contain a line break");
    }
  };
  check("format", h.format);
  check("preset", h.preset);
  check("architecture", h.architecture);
  if (h.format.empty()) throw std::invalid_argument("checkpoint header needs a format");
  return std::string(kMagicLine) + "\nformat " + h.format + "\npreset " + h.preset +
         "\narchitecture " + h.architecture + "\nstep " + std::to_string(h.step) +
         "\npayload_bytes " + std::to_string(payload_bytes) + "\n";
}

bool ParseUnsigned(const std::string& text, unsigned long long max, int base,
                   unsigned long long* value) {
  if (text.empty() || text.size() > 20) return false;
  for (const char c : text) {
    const bool digit = c >= '0' && c <= '9';
    const bool hex = (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
    if (!digit && !(base == 16 && hex)) return false;
  }
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text.c_str(), &end, base);
  if (errno != 0 || *end != '\0' || v > max) return false;
  *value = v;
  return true;
}

}  // namespace

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  static const std::array<uint32_t, 256> table = MakeCrcTable();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

void WriteCheckpointFile(const std::string& path, const CheckpointHeader& header,
                         const std::string& payload) {
  const std::string text = HeaderText(header, payload.size());
  const uint32_t crc = Crc32(payload.data(), payload.size(), Crc32(text.data(), text.size()));
  char crc_line[32];
  std::snprintf(crc_line, sizeof(crc_line), "crc32 %08x\n", crc);
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text << crc_line;
    out.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    if (!out) throw FileError(path + ": write failed");
  });
}

CheckpointHeader ReadCheckpointFile(const std::string& path, std::string* payload) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw FileError(path + ": checkpoint file not found");
  }
  std::string bytes = ReadTextFile(path);
  size_t pos = 0;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw FileError(path + ":" + std::to_string(line_no) + ": " + what);
  };
  auto next_line = [&]() {
    ++line_no;
    const size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos || eol >= kMaxHeaderBytes) {
      fail("checkpoint header ends early (truncated file?)");
    }
    std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    return line;
  };
  if (bytes.compare(0, std::strlen(kMagicLine) + 1, std::string(kMagicLine) + "\n") != 0) {
    if (bytes.compare(0, 2, "PK") == 0) {
      throw FileError(path +
                      ": a bare LibTorch archive, not an lhmap checkpoint (written by an lhmap "
                      "before checkpoints had a header; retrain, or re-save it with that lhmap)");
    }
    throw FileError(path + ": not an lhmap checkpoint (expected first line '" + kMagicLine + "')");
  }
  next_line();
  CheckpointHeader h;
  // key value lines in this order, then payload_bytes and crc32.
  const char* keys[] = {"format", "preset", "architecture", "step", "payload_bytes", "crc32"};
  std::string values[6];
  size_t crc_line_start = 0;  // the checksum covers every byte before its own line
  for (int k = 0; k < 6; ++k) {
    crc_line_start = pos;
    const std::string line = next_line();
    const std::string key = keys[k];
    if (line.compare(0, key.size() + 1, key + " ") != 0) {
      fail("expected '" + key + " <value>', got '" + line.substr(0, 60) + "'");
    }
    values[k] = line.substr(key.size() + 1);
  }
  // Key k is on line k + 2 (after the magic line).
  auto fail_key = [&](int k, const std::string& what) {
    line_no = k + 2;
    fail(what);
  };
  h.format = values[0];
  h.preset = values[1];
  h.architecture = values[2];
  if (h.format.empty()) fail_key(0, "format is empty");
  unsigned long long step = 0, payload_bytes = 0, crc = 0;
  if (!ParseUnsigned(values[3], static_cast<unsigned long long>(INT64_MAX), 10, &step)) {
    fail_key(3, "step must be a non-negative integer, got '" + values[3].substr(0, 30) + "'");
  }
  h.step = static_cast<int64_t>(step);
  if (!ParseUnsigned(values[4], ~0ull, 10, &payload_bytes)) {
    fail_key(4,
             "payload_bytes must be a non-negative integer, got '" + values[4].substr(0, 30) + "'");
  }
  if (values[5].size() != 8 || !ParseUnsigned(values[5], 0xFFFFFFFFull, 16, &crc)) {
    fail_key(5, "crc32 must be 8 hexadecimal digits, got '" + values[5].substr(0, 30) + "'");
  }
  if (payload_bytes != bytes.size() - pos) {
    throw FileError(path + ": header says " + std::to_string(payload_bytes) +
                    " payload bytes, the file has " + std::to_string(bytes.size() - pos) +
                    " (truncated or appended to)");
  }
  const uint32_t actual =
      Crc32(bytes.data() + pos, bytes.size() - pos, Crc32(bytes.data(), crc_line_start));
  if (actual != static_cast<uint32_t>(crc)) {
    char what[96];
    std::snprintf(what, sizeof(what), ": checksum mismatch (header %08llx, contents %08x)", crc,
                  actual);
    throw FileError(path + what + ": the file is damaged");
  }
  if (payload != nullptr) {  // the file's bytes become the payload, without a copy
    bytes.erase(0, pos);
    *payload = std::move(bytes);
  }
  return h;
}

}  // namespace lhmap
