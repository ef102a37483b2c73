// What the store keeps is what it serves: trace blobs round-trip bit for bit through the codec
// (and old 'f64le' rows still read), a damaged blob is refused by name, the run list reads no
// configs, events are capped and paged, and a database file replaced under the server turns the
// store read-only ("degraded") instead of storing into a file nobody will open again.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "db/migrations.hpp"
#include "db/run_store.hpp"
#include "db/sqlite.hpp"
#include "db/trace_codec.hpp"
#include "temp_db.hpp"

using namespace pealab::db;
namespace codec = pealab::db::trace_codec;

namespace {

// Channels like a run records, plus the awkward values: every bit pattern must come back.
std::vector<std::vector<double>> channels(std::size_t n) {
  std::vector<double> t(n), sine(n), adc(n), zero(n, 0.0), noise(n), odd(n);
  std::mt19937_64 rng(7);
  const double q = 20.0 / 65535.0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::int64_t>(i) - 5000;  // settle: negative times first
    t[i] = static_cast<double>(k) * 2e-4;
    sine[i] = 5.0 + 2.0 * std::sin(2 * M_PI * t[i]);
    adc[i] = -10.0 + std::floor((sine[i] + 10.0) / q + 0.5) * q;
    noise[i] = std::bit_cast<double>(rng());  // any bits at all, NaNs included
  }
  const double specials[] = {0.0, -0.0, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::denorm_min(),
                             -std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::lowest(), 1e-300, -1e300};
  for (std::size_t i = 0; i < n; ++i) odd[i] = specials[i % std::size(specials)];
  return {t, sine, adc, zero, noise, odd};
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

const std::vector<std::string> kNames{"t", "sine", "adc", "zero", "noise", "odd"};

std::int64_t stored_run(RunStore& store, const std::vector<std::vector<double>>& cols) {
  NewRun nr;
  nr.name = "r";
  nr.controller = "open_loop";
  nr.config_json = "{}";
  const auto id = store.create_run(nr);
  store.start_run(id);
  RunResult res;
  res.status = "completed";
  res.metrics_json = "{}";
  res.steps_done = static_cast<std::int64_t>(cols[0].size());
  res.dt = 2e-4;
  res.channel_names = kNames;
  for (const auto& c : cols) res.channels.emplace_back(c);
  EXPECT_TRUE(store.save_result(id, res));
  return id;
}

}  // namespace

TEST(TraceCodec, RoundTripIsBitExactForEveryChannelAndWindow) {
  const std::size_t n = 2 * codec::kBlockSamples + 12345;  // three blocks, the last one short
  for (const auto& col : channels(n)) {
    const auto enc = codec::encode(col);
    const codec::ReadBytes read = [&](std::size_t off, std::span<std::byte> out) {
      ASSERT_LE(off + out.size(), enc.blob.size());
      std::memcpy(out.data(), enc.blob.data() + off, out.size());
    };
    std::vector<double> out;
    codec::decode(read, enc.blob.size(), enc.checksum, n, 0, n, out);
    EXPECT_TRUE(same_bits(out, col));
    // Windows inside one block, across a block boundary, at the end, empty.
    for (auto [b, e] : {std::pair<std::size_t, std::size_t>{10, 20}, {codec::kBlockSamples - 5, codec::kBlockSamples + 5},
                        {n - 3, n}, {7, 7}}) {
      codec::decode(read, enc.blob.size(), enc.checksum, n, b, e, out);
      EXPECT_TRUE(same_bits(out, std::vector<double>(col.begin() + b, col.begin() + e))) << b << ".." << e;
    }
  }
}

TEST(TraceCodec, SmoothAndQuantisedChannelsShrink) {
  const auto cols = channels(codec::kBlockSamples);
  // t, the ADC codes and zeros shrink a lot; noise (random bits) may not shrink at all.
  EXPECT_LT(codec::encode(cols[0]).blob.size() * 20, cols[0].size() * 8);
  EXPECT_LT(codec::encode(cols[2]).blob.size() * 5, cols[2].size() * 8);
  EXPECT_LT(codec::encode(cols[3]).blob.size() * 100, cols[3].size() * 8);
}

TEST(RunStoreTraces, StoredCompressedWithChecksumAndReadBackBitExact) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  const std::size_t n = codec::kBlockSamples + 1000;
  const auto cols = channels(n);
  const auto id = stored_run(store, cols);
  {
    Connection c(tmp.path(), false);
    auto s = c.prepare("SELECT encoding, checksum IS NOT NULL, length(data) FROM traces WHERE run_id = ?1 AND channel = 't'");
    s.bind(1, id);
    ASSERT_TRUE(s.step());
    EXPECT_EQ(s.text(0), codec::kEncoding);
    EXPECT_EQ(s.int64(1), 1);
    EXPECT_LT(s.int64(2), static_cast<std::int64_t>(n * 8 / 20));
  }
  const auto all = store.load_channels(id, kNames);
  ASSERT_EQ(all.size(), kNames.size());
  for (std::size_t i = 0; i < kNames.size(); ++i) EXPECT_TRUE(same_bits(all[i].samples, cols[i])) << kNames[i];
  const auto w = store.load_channels(id, {"sine"}, codec::kBlockSamples - 2, codec::kBlockSamples + 2);
  EXPECT_TRUE(same_bits(w[0].samples, std::vector<double>(cols[1].begin() + codec::kBlockSamples - 2,
                                                          cols[1].begin() + codec::kBlockSamples + 2)));
}

TEST(RunStoreTraces, ACorruptBlobIsRefusedByName) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  const auto cols = channels(3 * codec::kBlockSamples);
  const auto id = stored_run(store, cols);
  // Flip one byte in the last block of "sine" (and, separately, in the block table of "adc").
  {
    Connection c(tmp.path(), false);
    for (const char* ch : {"sine", "adc"}) {
      std::int64_t rowid = 0, size = 0;
      {
        auto s = c.prepare("SELECT id, length(data) FROM traces WHERE run_id = ?1 AND channel = ?2");
        s.bind(1, id).bind(2, ch);
        ASSERT_TRUE(s.step());
        rowid = s.int64(0);
        size = s.int64(1);
      }
      sqlite3_blob* blob = nullptr;
      ASSERT_EQ(sqlite3_blob_open(c.handle(), "main", "traces", "data", rowid, 1, &blob), SQLITE_OK);
      const int at = std::string(ch) == "sine" ? static_cast<int>(size - 10) : 6;
      unsigned char b = 0;
      sqlite3_blob_read(blob, &b, 1, at);
      b ^= 0x40;
      sqlite3_blob_write(blob, &b, 1, at);
      sqlite3_blob_close(blob);
    }
  }
  try {
    store.load_channels(id, {"sine"});
    FAIL() << "a flipped byte was served";
  } catch (const CorruptTrace& e) {
    EXPECT_NE(std::string(e.what()).find("trace of run " + std::to_string(id) + " channel sine is corrupt"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(store.load_channels(id, {"adc"}, 0, 10), CorruptTrace) << "the block table is checked on every read";
  // A window that does not touch the damaged block still reads (each block has its checksum).
  EXPECT_NO_THROW(store.load_channels(id, {"sine"}, 0, 10));
  EXPECT_TRUE(same_bits(store.load_channels(id, {"zero"})[0].samples, cols[3]));
}

TEST(RunStoreTraces, OldF64leRowsStillRead) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  const std::vector<double> x{1.0, -0.0, 2.0 / 3.0, 1e-300, std::numeric_limits<double>::infinity()};
  {
    // A database as 0003 left it: a run with a raw float64 trace and no checksum column.
    Connection c(path, true);
    for (int v = 0; v < 3; ++v) {
      c.exec_script("BEGIN;");
      c.exec_script(kMigrations[v].sql);
      c.exec_script(("PRAGMA user_version = " + std::to_string(v + 1) + "; COMMIT;").c_str());
    }
    c.exec_script(
        "INSERT INTO runs (name, status, pace, controller, backend, config, dt, total_steps, created_at, version) "
        "VALUES ('old', 'completed', 'fast', 'open_loop', 'sim', '{}', 0.0002, 5, '2026-01-01T00:00:00.000Z', '0.0.1')");
    auto s = c.prepare("INSERT INTO traces (run_id, idx, channel, dt, samples, data) VALUES (1, 0, 'x', 0.0002, 5, ?1)");
    s.bind_blob(1, std::as_bytes(std::span<const double>(x)));
    s.exec();
  }
  RunStore store(path);
  EXPECT_EQ(store.schema_version(), RunStore::latest_schema_version());  // migrated through every step
  EXPECT_TRUE(same_bits(store.load_channels(1, {"x"})[0].samples, x));
  EXPECT_TRUE(same_bits(store.load_channels(1, {"x"}, 1, 3)[0].samples, std::vector<double>(x.begin() + 1, x.begin() + 3)));
  // New rows may still be written raw (benchmarks): read back the same.
  RunStore::Options o;
  o.trace_encoding = "f64le";
  pealab::test::TempDb tmp2;
  RunStore raw(tmp2.path(), o);
  const auto cols = channels(1000);
  const auto id = stored_run(raw, cols);
  EXPECT_TRUE(same_bits(raw.load_channels(id, {"noise"})[0].samples, cols[4]));
}

TEST(RunStoreList, ReadsNoConfig) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  NewRun nr;
  nr.name = "huge config";
  nr.controller = "open_loop";
  nr.config_json = "{\"pad\":\"" + std::string(8 << 20, 'x') + "\"}";
  const auto id = store.create_run(nr);
  RunFilter f;
  f.limit = 500;
  const auto page = store.list_runs(f);
  ASSERT_EQ(page.runs.size(), 1u);
  EXPECT_EQ(page.runs[0].name, "huge config");
  EXPECT_TRUE(page.runs[0].config_json.empty()) << "the list read the config";
  EXPECT_EQ(store.get_run(id)->config_json.size(), nr.config_json.size()) << "the detail still has it";
}

TEST(RunStoreEvents, CappedPerRunAndPaged) {
  pealab::test::TempDb tmp;
  RunStore::Options o;
  o.max_events = 10;
  RunStore store(tmp.path(), o);
  NewRun nr;
  nr.name = "flood";
  nr.controller = "open_loop";
  nr.config_json = "{}";
  const auto id = store.create_run(nr);  // + 1 status event
  store.start_run(id);                   // + 1 status event
  int stored = 0;
  for (int i = 0; i < 50; ++i) stored += store.append_event(id, i * 0.1, "param", "{\"i\":" + std::to_string(i) + "}").has_value();
  EXPECT_EQ(stored, 10);
  EXPECT_TRUE(store.append_event(id, 5.0, "stop", "{}")) << "stop and status events are always stored";
  EXPECT_EQ(store.get_run(id)->events_dropped, 40);
  const auto latest = store.latest_events(id, 3);
  EXPECT_EQ(latest.total, 13);
  EXPECT_EQ(latest.dropped, 40);
  ASSERT_EQ(latest.events.size(), 3u);
  EXPECT_EQ(latest.events.back().kind, "stop");
  EXPECT_LT(latest.events[0].id, latest.events[1].id);
  // Paging: after=0, 5 at a time, covers all 13 in order.
  std::vector<std::int64_t> seen;
  std::int64_t after = 0;
  for (int pages = 0; pages < 10; ++pages) {
    const auto p = store.events_after(id, after, 5);
    for (const auto& e : p.events) seen.push_back(e.id);
    if (p.events.size() < 5) break;
    after = p.events.back().id;
  }
  EXPECT_EQ(seen.size(), 13u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

TEST(RunStoreFile, ReplacedOrDeletedDatabaseDegradesToReadOnly) {
  for (const bool replace : {true, false}) {
    pealab::test::TempDb tmp;
    const std::string path = tmp.path();
    RunStore store(path);
    const auto cols = channels(100);
    const auto id = stored_run(store, cols);
    EXPECT_EQ(store.health().status, "ok");
    std::filesystem::rename(path, path + ".moved");
    if (replace) std::filesystem::copy_file(path + ".moved", path);
    const auto h = store.health();
    EXPECT_EQ(h.status, "degraded");
    EXPECT_NE(h.reason.find(replace ? "replaced" : "deleted"), std::string::npos) << h.reason;
    NewRun nr;
    nr.name = "after";
    nr.controller = "open_loop";
    nr.config_json = "{}";
    EXPECT_THROW(store.create_run(nr), Unavailable) << "a run would be 'stored' in a file nobody opens again";
    EXPECT_THROW(store.remove_run(id), Unavailable);
    EXPECT_EQ(store.health().status, "degraded") << "it stays loud";
  }
}

TEST(RunStoreFile, StaleActiveRowsCanBeForcedToEnd) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  NewRun nr;
  nr.name = "stuck";
  nr.controller = "open_loop";
  nr.config_json = "{}";
  const auto id = store.create_run(nr);
  EXPECT_EQ(store.remove_run(id), RemoveResult::kActive);
  EXPECT_EQ(store.remove_run(id, true), RemoveResult::kRemoved);
}

TEST(RunStoreFile, UpkeepPragmasAndReserve) {
  pealab::test::TempDb tmp;
  RunStore::Options o;
  o.reserve_bytes = 1 << 20;
  { RunStore store(tmp.path(), o); EXPECT_GE(store.health().reserve_bytes, 1u << 20); }
  Connection c(tmp.path(), false);
  auto s = c.prepare("PRAGMA auto_vacuum");
  s.step();
  EXPECT_EQ(s.int64(0), 2) << "INCREMENTAL";
}

TEST(RunStoreFile, OlderDatabaseGetsIncrementalAutoVacuumOnce) {
  pealab::test::TempDb tmp;
  {
    Connection c(tmp.path(), true);
    c.exec_script("BEGIN;");
    c.exec_script(kMigrations[0].sql);
    c.exec_script("PRAGMA user_version = 1; COMMIT;");
  }
  { RunStore store(tmp.path()); EXPECT_NE(store.startup_note().find("VACUUM"), std::string::npos); }
  Connection c(tmp.path(), false);
  auto s = c.prepare("PRAGMA auto_vacuum");
  s.step();
  EXPECT_EQ(s.int64(0), 2);
}

TEST(RunStoreFile, DamagedDatabaseIsRefusedAtStart) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  {
    RunStore store(path);
    const auto cols = channels(20000);
    for (int i = 0; i < 3; ++i) stored_run(store, cols);
  }
  std::int64_t page = 0, page_size = 0;
  {
    Connection c(path, false);
    auto s = c.prepare("SELECT rootpage FROM sqlite_master WHERE name = 'runs_by_status'");
    ASSERT_TRUE(s.step());
    page = s.int64(0);
    auto p = c.prepare("PRAGMA page_size");
    p.step();
    page_size = p.int64(0);
  }
  {
    // Junk over one index page (the schema page stays readable: only quick_check can tell).
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp((page - 1) * page_size);
    const std::string junk(static_cast<std::size_t>(page_size), '\x5a');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  try {
    RunStore store(path);
    FAIL() << "a damaged database was opened";
  } catch (const DbError& e) {
    EXPECT_NE(std::string(e.what()).find("quick_check"), std::string::npos) << e.what();
  }
}
