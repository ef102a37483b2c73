// Min/max decimation keeps every extreme at its true time, the first and last samples, and
// stays within its point budget; time windows are inclusive.
#include "api/trace_table.hpp"

#include <gtest/gtest.h>

#include <matio.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "http/work_pool.hpp"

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

namespace {
// A table large enough to be formatted in pieces (in parallel on a pool): every kind of double
// (random bit patterns: all exponents, subnormals, NaN), a time ramp, repeats, -0, infinities.
TraceTable large_table() {
  TraceTable t;
  t.names = {"t", "x", "u", "w\"q"};
  t.columns.resize(4);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> um(-25.0, 25.0);
  for (std::size_t i = 0; i < 30'011; ++i) {
    t.columns[0].push_back((static_cast<double>(i) - 5000.0) * 0.0002);
    t.columns[1].push_back(std::bit_cast<double>(rng()));
    t.columns[2].push_back(i % 3 ? t.columns[2].empty() ? 0.0 : t.columns[2].back() : um(rng));
    t.columns[3].push_back(i % 1000 == 0 ? -0.0 : i % 1001 == 0 ? std::numeric_limits<double>::infinity() : um(rng));
  }
  return t;
}

// The same text one plain pass of to_chars writes (what the answers always were).
std::string one_pass_json(const TraceTable& t) {
  std::string out = "{";
  for (std::size_t i = 0; i < t.names.size(); ++i) {
    if (i) out += ",";
    append_json_string(out, t.names[i]);
    out += ":[";
    for (std::size_t k = 0; k < t.columns[i].size(); ++k) {
      if (k) out += ",";
      append_json_number(out, t.columns[i][k]);
    }
    out += "]";
  }
  return out + "}";
}

std::string on_pool(const std::function<std::string()>& build) {
  pealab::http::WorkPool pool("test", 2, 8);
  std::promise<std::string> done;
  EXPECT_TRUE(pool.post([&] { done.set_value(build()); }));
  return done.get_future().get();
}
}  // namespace

// The numbers of a large answer read back as the very doubles (bit for bit; non-finite as null),
// in the JSON shape of before, with the same text whether built alone or on a pool's threads.
TEST(Encodings, LargeJsonRoundTripsBitForBit) {
  const TraceTable t = large_table();
  std::string alone;
  append_columns_json(alone, t);
  const std::string pooled = on_pool([&] {
    std::string s = "{\"id\":1,\"columns\":";
    append_columns_json(s, t);
    return s;
  });
  EXPECT_EQ(pooled, "{\"id\":1,\"columns\":" + alone);
  EXPECT_EQ(alone, one_pass_json(t));
  const auto doc = nlohmann::json::parse(alone);  // valid JSON
  ASSERT_EQ(doc.size(), t.names.size());
  std::size_t compared = 0;
  for (std::size_t i = 0; i < t.names.size(); ++i) {
    const auto& col = doc.at(t.names[i]);
    ASSERT_EQ(col.size(), t.columns[i].size()) << t.names[i];
    for (std::size_t k = 0; k < col.size(); ++k) {
      const double v = t.columns[i][k];
      if (!std::isfinite(v)) {
        ASSERT_TRUE(col[k].is_null()) << t.names[i] << "[" << k << "]";
        continue;
      }
      if (v == 0 && std::signbit(v)) {  // "-0": a JSON parser may read it as the integer 0
        ASSERT_EQ(col[k].get<double>(), 0.0);
        continue;
      }
      ASSERT_EQ(std::bit_cast<std::uint64_t>(col[k].get<double>()), std::bit_cast<std::uint64_t>(v))
          << t.names[i] << "[" << k << "] " << col[k].dump();
      ++compared;
    }
  }
  EXPECT_GT(compared, 110'000u);
  EXPECT_NE(alone.find("-0,"), std::string::npos) << "-0 keeps its sign in the text";
}

// CSV: one row per sample, each number as to_chars writes it, read back bit for bit by strtod.
TEST(Encodings, LargeCsvRoundTripsBitForBit) {
  const TraceTable t = large_table();
  const std::string alone = to_csv(t);
  EXPECT_EQ(on_pool([&] { return to_csv(t); }), alone);
  std::istringstream in(alone);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,x,u,w\"q");
  std::size_t row = 0;
  while (std::getline(in, line)) {
    std::size_t at = 0;
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      const std::size_t end = std::min(line.find(',', at), line.size());
      const std::string cell = line.substr(at, end - at);
      const double v = t.columns[i][row];
      char expect[64];
      EXPECT_EQ(cell, std::string(expect, std::to_chars(expect, expect + sizeof expect, v).ptr));
      if (!std::isnan(v)) {
        ASSERT_EQ(std::bit_cast<std::uint64_t>(std::strtod(cell.c_str(), nullptr)), std::bit_cast<std::uint64_t>(v)) << cell;
      }
      at = end + 1;
    }
    ++row;
  }
  EXPECT_EQ(row, t.rows());
}

// A channel shorter than t (a store whose channels differ in length: damaged or edited by hand)
// gives as many CSV rows as the shortest column, as write_csv always did: no column is read
// beyond its end, small or large (in pieces).
TEST(Encodings, CsvStopsAtTheShortestColumn) {
  for (const std::size_t rows : {std::size_t{10}, std::size_t{200'000}}) {
    TraceTable t;
    t.names = {"t", "x"};
    t.columns.resize(2);
    for (std::size_t i = 0; i < rows; ++i) t.columns[0].push_back(static_cast<double>(i));
    t.columns[1] = {1.5, 2.5, 3.5};
    const std::string csv = to_csv(t);
    EXPECT_TRUE(csv == "t,x\n0,1.5\n1,2.5\n2,3.5\n")
        << rows << " rows of t: " << csv.size() << " bytes, beginning " << csv.substr(0, 60);
  }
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
