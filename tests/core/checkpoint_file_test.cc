#include "lhmap/core/checkpoint_file.h"

#include <gtest/gtest.h>

#include <string>

#include "lhmap/core/io.h"
#include "test_util.h"

namespace lhmap {
namespace {

// Every failure must name the file; these check the reason too.
void ExpectFileError(const std::string& path, const std::string& reason) {
  try {
    ReadCheckpointFile(path, nullptr);
    ADD_FAILURE() << path << ": read without error, expected '" << reason << "'";
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(reason), std::string::npos) << what;
  }
}

std::string Payload() {
  std::string p = "PK";
  for (int i = 0; i < 5000; ++i) p += static_cast<char>((i * 7919) % 251);
  return p;
}

TEST(CheckpointFile, Crc32MatchesTheStandardCheckValue) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
  EXPECT_EQ(Crc32("", 0), 0u);
  // Continuing a CRC over a second part equals the CRC of the whole.
  EXPECT_EQ(Crc32("56789", 5, Crc32("1234", 4)), 0xCBF43926u);
}

TEST(CheckpointFile, RoundTripKeepsHeaderAndPayload) {
  test::TempDir dir;
  const CheckpointHeader h{"lhmap-posenet-v1", "cpu", "in 192x640 enc 8 16", 3401};
  const std::string payload = Payload();
  WriteCheckpointFile(dir / "a.ckpt", h, payload);
  std::string read;
  const CheckpointHeader r = ReadCheckpointFile(dir / "a.ckpt", &read);
  EXPECT_EQ(r.format, h.format);
  EXPECT_EQ(r.preset, h.preset);
  EXPECT_EQ(r.architecture, h.architecture);
  EXPECT_EQ(r.step, h.step);
  EXPECT_EQ(read, payload);
  // The header is text a user can read with `head`.
  EXPECT_EQ(ReadTextFile(dir / "a.ckpt").rfind("lhmap-checkpoint 1\nformat lhmap-posenet-v1\n", 0),
            0u);
  // An empty payload is valid too.
  WriteCheckpointFile(dir / "empty.ckpt", h, "");
  EXPECT_EQ(ReadCheckpointFile(dir / "empty.ckpt", &read).step, 3401);
  EXPECT_TRUE(read.empty());
}

TEST(CheckpointFile, RejectsBadHeaderValuesWhenWriting) {
  test::TempDir dir;
  EXPECT_THROW(WriteCheckpointFile(dir / "a.ckpt", {"f", "cpu\nstep 9", "a", 0}, ""),
               std::invalid_argument);
  EXPECT_THROW(WriteCheckpointFile(dir / "a.ckpt", {"", "cpu", "a", 0}, ""), std::invalid_argument);
}

TEST(CheckpointFile, EveryDamageIsAnErrorNamingTheFile) {
  test::TempDir dir;
  const std::string good_path = dir / "good.ckpt";
  WriteCheckpointFile(good_path, {"lhmap-posenet-v1", "cpu", "arch", 12}, Payload());
  const std::string good = ReadTextFile(good_path);
  const size_t payload_at = good.size() - Payload().size();
  auto write = [&](const std::string& name, const std::string& bytes) {
    const std::string path = dir / name;
    test::WriteText(path, bytes);
    return path;
  };
  ExpectFileError(dir / "missing.ckpt", "not found");
  ExpectFileError(write("empty.ckpt", ""), "not an lhmap checkpoint");
  ExpectFileError(write("text.ckpt", "hello\n"), "not an lhmap checkpoint");
  ExpectFileError(write("bare.ckpt", Payload()), "bare LibTorch archive");
  // Cut inside the header, inside the payload, and bytes appended.
  ExpectFileError(write("cut_header.ckpt", good.substr(0, 40)), "ends early");
  ExpectFileError(write("cut_payload.ckpt", good.substr(0, good.size() - 100)), "truncated");
  ExpectFileError(write("appended.ckpt", good + "x"), "appended");
  // One flipped bit anywhere in the payload or in a header value fails the checksum.
  for (size_t at : {payload_at, payload_at + 2500, good.size() - 1}) {
    std::string bad = good;
    bad[at] ^= 0x10;
    ExpectFileError(write("flip.ckpt", bad), "checksum mismatch");
  }
  std::string bad_step = good;
  bad_step.replace(bad_step.find("step 12"), 7, "step 13");
  ExpectFileError(write("step.ckpt", bad_step), "checksum mismatch");
  // Malformed lines name their line number.
  std::string no_arch = good;
  no_arch.replace(no_arch.find("architecture"), 12, "architectur_");
  ExpectFileError(write("key.ckpt", no_arch), ":4: expected 'architecture <value>'");
  std::string neg_step = good;
  neg_step.replace(neg_step.find("step 12"), 7, "step -1");
  ExpectFileError(write("neg.ckpt", neg_step), ":5: step must be a non-negative integer");
  std::string bad_crc = good;
  bad_crc.replace(bad_crc.find("crc32 ") + 6, 2, "0x");
  ExpectFileError(write("crc.ckpt", bad_crc), ":7: crc32 must be 8 hexadecimal digits");
}

}  // namespace
}  // namespace lhmap
