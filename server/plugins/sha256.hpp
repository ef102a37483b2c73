#pragma once
// SHA-256 (FIPS 180-4, OpenSSL's libcrypto) of a file, so a stored run can be traced to the exact
// plugin binary.
#include <string>

namespace pealab::plugins {

/// Lower-case hex SHA-256 of the file's bytes. Throws std::runtime_error if it cannot be read.
std::string sha256_file(const std::string& path);
/// Lower-case hex SHA-256 of `data`.
std::string sha256_hex(const std::string& data);

}  // namespace pealab::plugins
