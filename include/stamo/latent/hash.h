#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace stamo {

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3) of
/// `size` bytes, continuing from `state` (pass the previous result to hash in
/// pieces). Not cryptographic: it detects accidental change, not tampering.
uint64_t fnv1a64(const void* data, size_t size, uint64_t state = 0xcbf29ce484222325ULL);

/// The 16-digit lowercase hex form of a 64-bit hash (leading zeros kept).
std::string hash_hex(uint64_t h);

/// FNV-1a 64 of a byte string, as 16 hex digits.
std::string bytes_hash(std::string_view bytes);

/// FNV-1a 64 of a file's whole content, as 16 hex digits (the content hashes
/// of a model bundle). Throws std::runtime_error naming the file if it cannot
/// be read.
std::string file_hash(const std::filesystem::path& path);

}  // namespace stamo
