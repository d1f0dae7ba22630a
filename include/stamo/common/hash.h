#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace stamo {

/// Incremental SHA-256 (FIPS 180-4). Feed bytes with update(), read the digest once
/// with digest() or hex_digest() (the object is then spent; reset() starts over).
class Sha256 {
 public:
  Sha256() { reset(); }
  void reset();
  void update(const void* data, size_t size);
  void update(std::string_view bytes) { update(bytes.data(), bytes.size()); }
  /// The 32-byte digest of everything fed since reset().
  std::array<uint8_t, 32> digest();
  /// The digest as 64 lowercase hex digits.
  std::string hex_digest();

 private:
  void block(const uint8_t* p);
  std::array<uint32_t, 8> h_{};
  std::array<uint8_t, 64> buf_{};
  size_t used_ = 0;
  uint64_t bytes_ = 0;
};

/// Number of hex digits of a SHA-256 hex digest.
inline constexpr size_t kSha256HexDigits = 64;

/// SHA-256 of a byte string, as 64 lowercase hex digits.
std::string sha256_hex(std::string_view bytes);

/// SHA-256 of a file's whole content, as 64 lowercase hex digits: the content hash of
/// every file a model bundle lists (tamper evidence, not only corruption). Throws
/// std::runtime_error naming the file if it cannot be read.
std::string file_hash(const std::filesystem::path& path);

/// SHA-256 of a byte string, as 64 hex digits (same digest as file_hash of a file
/// holding `bytes`).
std::string bytes_hash(std::string_view bytes);

/// Whether `s` is a lowercase hex digest of `digits` digits.
bool is_hex_digest(std::string_view s, size_t digits = kSha256HexDigits);

/// Lowercase hex of raw bytes.
std::string to_hex(const uint8_t* data, size_t size);

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3) of `size`
/// bytes, continuing from `state` (pass the previous result to hash in pieces). Not
/// cryptographic: a fingerprint of content, kept because model files record such
/// fingerprints (an encoder's weights hash, bundles written before SHA-256). Never use
/// it as evidence that content was not changed on purpose.
uint64_t fnv1a64(const void* data, size_t size, uint64_t state = 0xcbf29ce484222325ULL);

/// The start value (instead of FNV's offset basis) of the FNV-1a fingerprints the project wrote
/// before it used SHA-256: 1469598103934665603, the basis 14695981039346656037 a digit short. Kept
/// because shipped files record fingerprints computed from it (the built-in encoder's weights hash in
/// head files, a data manifold's content fingerprint), and the client's replica choice uses it.
inline constexpr uint64_t kFnv1a64ShortBasis = 1469598103934665603ULL;

/// FNV-1a 64 of a file's whole content, as 16 hex digits (the content hashes of
/// manifests written before SHA-256; `stamo bundle rehash` checks them). Throws
/// std::runtime_error naming the file if it cannot be read.
std::string file_fnv1a64(const std::filesystem::path& path);

/// The 16-digit lowercase hex form of a 64-bit hash (leading zeros kept).
std::string hash_hex(uint64_t h);

}  // namespace stamo
