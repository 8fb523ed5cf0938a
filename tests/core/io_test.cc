#include "lhmap/core/io.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "test_util.h"

namespace lhmap {
namespace {
namespace fs = std::filesystem;

TEST(Io, SplitLinesAcceptsCrLf) {
  EXPECT_EQ(SplitLines("a\r\nb\nc"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(SplitLines(""), std::vector<std::string>{});
}

TEST(Io, ParseNumbers) {
  std::vector<double> v;
  EXPECT_TRUE(ParseNumbers(" 1 -2.5e3\t7 \r", &v));
  EXPECT_EQ(v, (std::vector<double>{1, -2500, 7}));
  EXPECT_FALSE(ParseNumbers("1 2x 3", &v));
  EXPECT_FALSE(ParseNumbers("1e999", &v));
}

TEST(Io, ParseCommaSeparatedNumbers) {
  std::vector<double> v;
  EXPECT_TRUE(ParseCommaSeparatedNumbers("1, -2.5e3,7 \r", &v));
  EXPECT_EQ(v, (std::vector<double>{1, -2500, 7}));
  EXPECT_TRUE(ParseCommaSeparatedNumbers(" ", &v));
  EXPECT_TRUE(v.empty());
  for (const char* bad : {"1,,2", "1,2,", ",1", "1 2,3", "1,x", "1,1e999", "1;2"}) {
    EXPECT_FALSE(ParseCommaSeparatedNumbers(bad, &v)) << bad;
  }
}

TEST(Io, AtomicWriteLeavesNoPartialFile) {
  test::TempDir dir;
  const std::string path = dir / "out.txt";
  WriteTextFileAtomically(path, "first");
  EXPECT_EQ(ReadTextFile(path), "first");
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](const std::string& tmp) {
                                     WriteTextFileAtomically(tmp, "partial");
                                     throw FileError("disk full");
                                   }),
               FileError);
  EXPECT_EQ(ReadTextFile(path), "first");  // the old file is intact
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);  // no temporary left behind
  EXPECT_THROW(WriteTextFileAtomically(dir / "no/such/dir/x.txt", "x"), FileError);
}

}  // namespace
}  // namespace lhmap
