#pragma once
// A database path in a fresh temporary directory, removed (with -wal and -shm) afterwards.
#include <filesystem>
#include <random>
#include <string>

namespace pealab::test {

class TempDb {
 public:
  TempDb() {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() / ("pealab-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
  }
  ~TempDb() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string path(const std::string& name = "test.db") const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

}  // namespace pealab::test
