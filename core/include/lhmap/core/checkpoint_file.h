// The lhmap checkpoint container (docs/network.md, "Checkpoints"): a short text header naming the
// network (format, preset, architecture fingerprint, training step) and a CRC-32 over the header
// lines and the payload, followed by the payload, a LibTorch archive of the parameters (and the
// optimizer state when saved for resuming). The header is read and the checksum verified without
// LibTorch, so a damaged file is rejected before LibTorch parses any of it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace lhmap {

/// What a checkpoint says it holds.
struct CheckpointHeader {
  std::string format;        ///< e.g. "lhmap-posenet-v1"
  std::string preset;        ///< the preset the network was built from
  std::string architecture;  ///< fingerprint of every architecture option
  int64_t step = 0;          ///< training steps done
};

/// CRC-32 (IEEE 802.3, the polynomial of zip and PNG); `crc` continues an earlier value.
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);

/// Writes header and payload atomically. Throws std::invalid_argument for a header value with a
/// line break or an empty name, FileError when the file cannot be written.
void WriteCheckpointFile(const std::string& path, const CheckpointHeader& header,
                         const std::string& payload);

/// Reads a checkpoint, checks its header and checksum, and returns the header; `payload` receives
/// the archive bytes. Throws FileError naming the file (and header line) on any problem: not a
/// checkpoint, an older lhmap checkpoint without this header, a malformed or unknown header line,
/// a size that does not match the file, a checksum mismatch.
CheckpointHeader ReadCheckpointFile(const std::string& path, std::string* payload);

}  // namespace lhmap
