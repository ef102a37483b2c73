// Static files come from the web root only, with the right content types.
#include "api/static_files.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

using pealab::api::StaticFiles;
namespace fs = std::filesystem;

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    base_ = fs::temp_directory_path() / ("pealab-static-" + std::to_string(rd()));
    fs::create_directories(base_ / "web" / "js");
    write(base_ / "web" / "index.html", "<h1>pealab</h1>");
    write(base_ / "web" / "js" / "main.js", "export {}");
    write(base_ / "web" / ".secret", "no");
    write(base_ / "outside.txt", "private");
    fs::create_symlink(base_ / "outside.txt", base_ / "web" / "link.txt");
  }
  void TearDown() override { fs::remove_all(base_); }
  static void write(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
  fs::path base_;
};

TEST_F(StaticFilesTest, ServesIndexAndTypes) {
  StaticFiles files((base_ / "web").string());
  auto r = files.serve("/");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.body, "<h1>pealab</h1>");
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  r = files.serve("/js/main.js");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(StaticFiles::content_type("a/b.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(StaticFiles::content_type("x.svg"), "image/svg+xml");
  EXPECT_EQ(StaticFiles::content_type("x.png"), "image/png");
}

TEST_F(StaticFilesTest, NothingOutsideTheRoot) {
  StaticFiles files((base_ / "web").string());
  for (const char* p : {"/../outside.txt", "/js/../../outside.txt", "/..", "/.secret", "/js", "/link.txt",
                        "/js//main.js", "/js\\..\\..\\outside.txt", "/nope.html"})
    EXPECT_EQ(files.serve(p).status, 404u) << p;
}

TEST_F(StaticFilesTest, OnlyTheDashboardsAssets) {
  // The web root is the source folder: its build files exist but are not served.
  write(base_ / "web" / "CMakeLists.txt", "add_custom_target()");
  write(base_ / "web" / "package.json", "{}");
  fs::create_directories(base_ / "web" / "node_modules" / "uplot");
  write(base_ / "web" / "node_modules" / "uplot" / "package.json", "{}");
  fs::create_directories(base_ / "web" / "vendor");
  write(base_ / "web" / "vendor" / "uPlot.esm.js", "export default 1");
  StaticFiles files((base_ / "web").string());
  for (const char* p : {"/CMakeLists.txt", "/package.json", "/node_modules/uplot/package.json", "/vendor.cmake"})
    EXPECT_EQ(files.serve(p).status, 404u) << p;
  EXPECT_EQ(files.serve("/vendor/uPlot.esm.js").status, 200u);
  EXPECT_EQ(files.serve("/index.html").status, 200u);
}

TEST_F(StaticFilesTest, MissingRootIs404) {
  StaticFiles files((base_ / "nope").string());
  EXPECT_EQ(files.serve("/").status, 404u);
}
