// SHA-256 against the FIPS 180-4 examples (NIST's "SHA256.pdf" / CSRC example values), padding
// boundaries, incremental feeding, files; FNV-1a 64 kept for fingerprints recorded in model files.
#include "stamo/common/hash.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
using namespace stamo;

namespace {

fs::path scratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "hash_test" / info->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string pattern(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 7 + 3) & 255);
  return s;
}

}  // namespace

TEST(Sha256, FipsExamplesGiveTheirDigests) {
  // FIPS 180-4 / NIST examples: "abc" (one block), the 448-bit two-block message, one million 'a'.
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqr"
                       "lmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

TEST(Sha256, LengthsAroundThePaddingBoundariesMatchAReferenceImplementation) {
  // Reference digests from Python's hashlib (OpenSSL) of the same byte pattern.
  const std::pair<size_t, const char*> cases[] = {
      {55, "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b"},
      {56, "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27"},
      {63, "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055"},
      {64, "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241"},
      {65, "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e"},
      {119, "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e"},
      {120, "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5"},
      {128, "d2742f1f4ac6bb7ca2b239ee18402ba8b3f9f8e652d2a72973c2b9ba11c08cf6"},
  };
  for (const auto& [n, hex] : cases) EXPECT_EQ(sha256_hex(pattern(n)), hex) << n << " bytes";
}

TEST(Sha256, FeedingInPiecesGivesTheOneShotDigest) {
  const std::string s = pattern(1000);
  for (size_t piece : {1u, 3u, 63u, 64u, 65u, 500u}) {
    Sha256 h;
    for (size_t i = 0; i < s.size(); i += piece) h.update(std::string_view(s).substr(i, piece));
    EXPECT_EQ(h.hex_digest(), sha256_hex(s)) << "pieces of " << piece;
  }
  Sha256 h;
  h.update("ab");
  (void)h.digest();
  h.reset();
  h.update("abc");
  EXPECT_EQ(h.hex_digest(), sha256_hex("abc")) << "reset() starts over";
}

TEST(FileHash, IsTheSha256OfTheContentAndNamesAMissingFile) {
  const fs::path d = scratch();
  const std::string big = pattern(300000);
  std::ofstream(d / "f.bin", std::ios::binary) << big;
  EXPECT_EQ(file_hash(d / "f.bin"), sha256_hex(big));
  EXPECT_EQ(bytes_hash(big), sha256_hex(big));
  EXPECT_TRUE(is_hex_digest(file_hash(d / "f.bin")));
  try {
    (void)file_hash(d / "none.bin");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("none.bin"), std::string::npos) << e.what();
  }
}

TEST(FileHash, OneChangedByteChangesTheHash) {
  const fs::path d = scratch();
  std::string s = pattern(5000);
  std::ofstream(d / "a.bin", std::ios::binary) << s;
  s[4321] ^= 1;
  std::ofstream(d / "b.bin", std::ios::binary) << s;
  EXPECT_NE(file_hash(d / "a.bin"), file_hash(d / "b.bin"));
}

TEST(HexDigest, AcceptsOnlyLowercaseHexOfTheGivenLength) {
  EXPECT_TRUE(is_hex_digest(std::string(64, 'a')));
  EXPECT_FALSE(is_hex_digest(std::string(63, 'a')));
  EXPECT_FALSE(is_hex_digest(std::string(64, 'A')));
  EXPECT_FALSE(is_hex_digest(std::string(63, 'a') + "g"));
  EXPECT_TRUE(is_hex_digest("0123456789abcdef", 16));
}

TEST(Fnv1a64, KnownValuesAndPiecewiseHashing) {
  EXPECT_EQ(hash_hex(fnv1a64("", 0)), "cbf29ce484222325");
  EXPECT_EQ(hash_hex(fnv1a64("a", 1)), "af63dc4c8601ec8c");
  EXPECT_EQ(hash_hex(fnv1a64("foobar", 6)), "85944171f73967e8");
  const std::string s = pattern(100);
  EXPECT_EQ(fnv1a64(s.data() + 10, s.size() - 10, fnv1a64(s.data(), 10)), fnv1a64(s.data(), s.size()));
  const fs::path d = scratch();
  std::ofstream(d / "f.bin", std::ios::binary) << s;
  EXPECT_EQ(file_fnv1a64(d / "f.bin"), hash_hex(fnv1a64(s.data(), s.size())));
}
