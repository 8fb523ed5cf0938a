// Shared by the libFuzzer targets: lhmap's parsers read files, so each input is written to a
// per-process temporary file first. A reader may reject an input only with lhmap's own error types
// (FileError, ConfigError) or std::invalid_argument; anything else (another exception, a crash, a
// sanitizer report, a hang) is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "lhmap/core/config.h"
#include "lhmap/core/io.h"

namespace lhmap::fuzz {

inline const std::string& TempPath(const char* suffix) {
  static const std::string path = "/tmp/lhmap_fuzz_" + std::to_string(getpid()) + "_" + suffix;
  return path;
}

template <typename Reader>
int ReadAsFile(const uint8_t* data, size_t size, const char* suffix, Reader read) {
  const std::string& path = TempPath(suffix);
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  try {
    read(path);
  } catch (const FileError&) {
  } catch (const std::invalid_argument&) {  // ConfigError and option checks
  }
  std::remove(path.c_str());
  return 0;
}

}  // namespace lhmap::fuzz
