// Small file helpers shared by every reader and writer: errors that name the file, atomic writes.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lhmap {

/// Thrown for unreadable or malformed input files; what() names the file (and line where known).
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads a whole text file; throws FileError naming the path if it cannot be opened.
std::string ReadTextFile(const std::string& path);
/// Splits text into lines, accepting LF and CR LF endings (a trailing CR is removed).
std::vector<std::string> SplitLines(const std::string& text);
/// Parses every whitespace-separated number of `text`. Returns false if a token is not a number.
bool ParseNumbers(const std::string& text, std::vector<double>* numbers);
/// Parses a comma-separated row of numbers (spaces around each allowed). Returns false if a
/// field is empty or not one number; an empty or blank `text` gives no numbers.
bool ParseCommaSeparatedNumbers(const std::string& text, std::vector<double>* numbers);

/// Writes a file atomically: `write` fills a temporary file beside `path`, which is renamed onto
/// `path` only after it succeeded, so a failure never leaves a partial file. Throws FileError.
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const std::string& tmp_path)>& write);
/// WriteFileAtomically for a text body.
void WriteTextFileAtomically(const std::string& path, const std::string& content);

}  // namespace lhmap
