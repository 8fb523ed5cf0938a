// printf-style formatting of one number, for report text (private to lhmap::pipeline).
#pragma once

#include <cstdio>
#include <string>

namespace lhmap::pipeline {

inline std::string Format(const char* fmt, double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, value);
  return buf;
}

}  // namespace lhmap::pipeline
