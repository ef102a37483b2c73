#pragma once
// The files around a database, seen from the file system: which file a path names now (to notice
// a database deleted or replaced while it is open), the space left on its file system, and a
// reserve file that is given back to make room when the disk is full (so deletes still work).
#include <cstdint>
#include <optional>
#include <string>

namespace pealab::db {

/// Device and inode of a file: equal identities are the same file.
struct FileIdentity {
  std::uint64_t dev = 0, ino = 0;
  bool operator==(const FileIdentity&) const = default;
};

/// The identity of the file `path` names now, or nullopt when there is none.
std::optional<FileIdentity> identity_of(const std::string& path);

/// Bytes of a file (0 when missing).
std::uint64_t file_bytes(const std::string& path);

/// Bytes free to unprivileged users on the file system holding `path` (nullopt on error).
std::optional<std::uint64_t> free_bytes(const std::string& path);

/// Creates `path` with `bytes` allocated (not sparse); false (nothing left behind) when the
/// space is not there.
bool allocate_file(const std::string& path, std::uint64_t bytes);

/// Removes a file; true when it existed.
bool remove_file(const std::string& path);

}  // namespace pealab::db
