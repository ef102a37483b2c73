// Min/max decimation keeps every extreme at its true time, the first and last samples, and
// stays within its point budget; time windows are inclusive.
#include "api/trace_table.hpp"

#include <gtest/gtest.h>

#include <matio.h>

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace pealab::api;

namespace {
TraceTable sine_with_spike(std::size_t n, std::size_t spike_at, double spike) {
  TraceTable t;
  t.names = {"t", "x", "u"};
  t.columns.resize(3);
  for (std::size_t i = 0; i < n; ++i) {
    t.columns[0].push_back(static_cast<double>(i) * 1e-3);
    t.columns[1].push_back(std::sin(static_cast<double>(i) * 0.01) + (i == spike_at ? spike : 0.0));
    t.columns[2].push_back(static_cast<double>(i % 7));
  }
  return t;
}
}  // namespace

TEST(TimeWindow, IsInclusive) {
  const std::vector<double> t{-0.2, -0.1, 0.0, 0.1, 0.2};
  EXPECT_EQ(time_window(t, 0.0, 0.1), (std::pair<std::size_t, std::size_t>{2, 4}));
  EXPECT_EQ(time_window(t, std::nullopt, std::nullopt), (std::pair<std::size_t, std::size_t>{0, 5}));
  EXPECT_EQ(time_window(t, 0.05, 0.06), (std::pair<std::size_t, std::size_t>{3, 3}));
  EXPECT_EQ(time_window(t, 1.0, 0.0), (std::pair<std::size_t, std::size_t>{5, 5}));
}

TEST(Decimate, KeepsSpikesEndsAndBudget) {
  auto t = sine_with_spike(50'000, 31'337, 40.0);
  const auto x_original = t.columns[1];
  decimate(t, 1000);
  EXPECT_TRUE(t.decimated);
  EXPECT_LE(t.rows(), 1000u);
  EXPECT_GT(t.rows(), 900u) << "uses most of the budget";
  EXPECT_DOUBLE_EQ(t.columns[0].front(), 0.0);
  EXPECT_DOUBLE_EQ(t.columns[0].back(), 49.999);
  // The spike is kept at its exact time.
  bool found = false;
  for (std::size_t i = 0; i < t.rows(); ++i)
    if (t.columns[1][i] > 30.0) {
      found = true;
      EXPECT_DOUBLE_EQ(t.columns[0][i], 31.337);
    }
  EXPECT_TRUE(found);
  // Rows stay aligned across channels and in time order.
  for (std::size_t i = 1; i < t.rows(); ++i) EXPECT_LT(t.columns[0][i - 1], t.columns[0][i]);
  for (std::size_t i = 0; i < t.rows(); ++i)
    EXPECT_EQ(t.columns[1][i], x_original[static_cast<std::size_t>(std::llround(t.columns[0][i] * 1e3))]);
}

TEST(Decimate, FullResolutionUnderTheBudget) {
  auto t = sine_with_spike(100, 5, 1.0);
  decimate(t, 100);
  EXPECT_FALSE(t.decimated);
  EXPECT_EQ(t.rows(), 100u);
  decimate(t, 0);
  EXPECT_EQ(t.rows(), 100u);
}

TEST(Decimate, MinMaxOfEveryBucket) {
  // 2 channels, budget 10: B = (10 - 2) / 4 = 2 buckets of 4 rows.
  std::vector<double> a{0, 5, 1, 2, 9, 3, -4, 8}, b{1, 1, 1, 1, 1, 1, 1, 1};
  const auto rows = minmax_rows({a, b}, 8, 6);
  // budget 6 with C = 2: B = 1; keeps min (row 6), max (row 4) of a, first (row 0) of b, ends.
  EXPECT_EQ(rows, (std::vector<std::size_t>{0, 4, 6, 7}));
  const auto rows2 = minmax_rows({a}, 8, 6);  // C = 1, B = 2: [0,4) -> 0, 1; [4,8) -> 6, 4
  EXPECT_EQ(rows2, (std::vector<std::size_t>{0, 1, 4, 6, 7}));
}

TEST(Decimate, NaNNeverHidesAnExtreme) {
  std::vector<double> a{NAN, 1, 7, NAN, -3, 2};
  const auto rows = minmax_rows({a}, 6, 4);  // one bucket
  EXPECT_EQ(rows, (std::vector<std::size_t>{0, 2, 4, 5}));
}

TEST(Encodings, JsonCsvMat) {
  TraceTable t;
  t.names = {"t", "x"};
  t.columns = {{0.0, 0.5}, {1.0 / 3.0, NAN}};
  std::string json;
  append_columns_json(json, t);
  EXPECT_EQ(json, R"({"t":[0,0.5],"x":[0.3333333333333333,null]})");
  EXPECT_EQ(to_csv(t), "t,x\n0,0.3333333333333333\n0.5,nan\n");
  std::string error;
  const auto mat = to_mat(t, false, error);
  ASSERT_TRUE(mat) << error;
  EXPECT_EQ(mat->substr(0, 6), "MATLAB");
  EXPECT_GT(mat->size(), 128u);
}

// The .mat's `pealab` struct as MATLAB and Octave read it: channels a cellstr, metrics with
// diagnostics a struct (its warnings a cellstr), numbers and NaN for null.
TEST(Encodings, MatMetaHasCellstrChannelsAndDiagnosticsStruct) {
  TraceTable t;
  t.names = {"t", "x", "u_nn"};
  t.columns = {{0.0, 0.5}, {1.0, 2.0}, {3.0, 4.0}};
  TraceMeta meta;
  meta.id = 7;
  meta.name = "mat me";
  meta.units = {"s", "um", ""};
  meta.metrics_json = R"({"e_rms": 0.25, "e_max": null, "diagnostics": {"samples": 2, "warnings": ["saturated", "chattering"],
                          "du_max": 0.5}, "empty": []})";
  std::string error;
  const auto bytes = to_mat(t, false, error, &meta);
  ASSERT_TRUE(bytes) << error;
  const std::string path = (std::filesystem::temp_directory_path() / "pealab-mat-meta-test.mat").string();
  {
    std::ofstream f(path, std::ios::binary);
    f << *bytes;
  }
  mat_t* mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(mat, nullptr);
  matvar_t* st = Mat_VarRead(mat, "pealab");
  ASSERT_NE(st, nullptr);
  ASSERT_EQ(st->class_type, MAT_C_STRUCT);
  auto text = [](matvar_t* v) { return std::string(static_cast<const char*>(v->data), v->nbytes); };

  matvar_t* ch = Mat_VarGetStructFieldByName(st, "channels", 0);
  ASSERT_NE(ch, nullptr);
  ASSERT_EQ(ch->class_type, MAT_C_CELL);
  ASSERT_EQ(ch->dims[0] * ch->dims[1], 3u);
  EXPECT_EQ(text(Mat_VarGetCell(ch, 0)), "t");
  EXPECT_EQ(text(Mat_VarGetCell(ch, 2)), "u_nn");

  matvar_t* m = Mat_VarGetStructFieldByName(st, "metrics", 0);
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(m->class_type, MAT_C_STRUCT);
  EXPECT_DOUBLE_EQ(*static_cast<double*>(Mat_VarGetStructFieldByName(m, "e_rms", 0)->data), 0.25);
  EXPECT_TRUE(std::isnan(*static_cast<double*>(Mat_VarGetStructFieldByName(m, "e_max", 0)->data)));
  matvar_t* d = Mat_VarGetStructFieldByName(m, "diagnostics", 0);
  ASSERT_NE(d, nullptr);
  ASSERT_EQ(d->class_type, MAT_C_STRUCT);
  EXPECT_DOUBLE_EQ(*static_cast<double*>(Mat_VarGetStructFieldByName(d, "du_max", 0)->data), 0.5);
  matvar_t* w = Mat_VarGetStructFieldByName(d, "warnings", 0);
  ASSERT_EQ(w->class_type, MAT_C_CELL);
  EXPECT_EQ(text(Mat_VarGetCell(w, 1)), "chattering");
  EXPECT_EQ(Mat_VarGetStructFieldByName(m, "empty", 0)->class_type, MAT_C_CELL);
  Mat_VarFree(st);
  Mat_Close(mat);
  std::filesystem::remove(path);
}
