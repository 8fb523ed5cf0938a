#include "lhmap/core/io.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lhmap {

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path + ": cannot open file (" + std::strerror(errno) + ")");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string::size_type start = 0;
  while (start < text.size()) {
    auto end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    start = end + 1;
  }
  return lines;
}

bool ParseNumbers(const std::string& text, std::vector<double>* numbers) {
  numbers->clear();
  const char* p = text.c_str();
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
    if (*p == '\0') return true;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || errno == ERANGE) return false;
    if (*end != '\0' && *end != ' ' && *end != '\t' && *end != '\r' && *end != '\n') return false;
    numbers->push_back(v);
    p = end;
  }
}

bool ParseCommaSeparatedNumbers(const std::string& text, std::vector<double>* numbers) {
  numbers->clear();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return true;
  std::vector<double> field;
  for (size_t start = 0;;) {
    const size_t comma = text.find(',', start);
    const size_t end = comma == std::string::npos ? text.size() : comma;
    if (!ParseNumbers(text.substr(start, end - start), &field) || field.size() != 1) return false;
    numbers->push_back(field[0]);
    if (comma == std::string::npos) return true;
    start = comma + 1;
  }
}

void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& tmp_path)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw FileError(path + ": output folder '" + dir.string() + "' does not exist");
  }
  const std::string tmp =
      (dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()))).string();
  try {
    write(tmp);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(tmp, ec);
    throw FileError(path + ": cannot write file (" + reason + ")");
  }
}

void WriteTextFileAtomically(const std::string& path, const std::string& content) {
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw FileError(path + ": cannot write file (" + std::strerror(errno) + ")");
    out << content;
    out.close();
    if (!out) throw FileError(path + ": write failed (" + std::strerror(errno) + ")");
  });
}

}  // namespace lhmap
