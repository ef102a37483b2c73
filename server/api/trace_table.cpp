#include "api/trace_table.hpp"

#include <matio.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "http/buffer_pool.hpp"
#include "http/work_pool.hpp"
#include "json/number_text.hpp"
#include "json/trace_csv.hpp"

namespace pealab::api {

std::pair<std::size_t, std::size_t> time_window(std::span<const double> t, std::optional<double> from,
                                                std::optional<double> to) {
  std::size_t b = 0, e = t.size();
  if (from) b = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), *from) - t.begin());
  if (to) e = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), *to) - t.begin());
  if (e < b) e = b;
  return {b, e};
}

std::vector<std::size_t> minmax_rows(const std::vector<std::span<const double>>& channels, std::size_t n,
                                     std::size_t max_points) {
  std::vector<std::size_t> rows;
  if (max_points == 0 || n <= max_points) {
    rows.resize(n);
    for (std::size_t i = 0; i < n; ++i) rows[i] = i;
    return rows;
  }
  const std::size_t c = std::max<std::size_t>(1, channels.size());
  const std::size_t buckets = std::max<std::size_t>(1, (max_points > 2 ? max_points - 2 : 0) / (2 * c));
  rows.reserve(2 + 2 * c * buckets);
  rows.push_back(0);
  for (std::size_t k = 0; k < buckets; ++k) {
    const std::size_t b = n * k / buckets, e = n * (k + 1) / buckets;
    if (b >= e) continue;
    if (channels.empty()) {  // only t: keep the bucket's ends
      rows.push_back(b);
      rows.push_back(e - 1);
      continue;
    }
    for (const auto& ch : channels) {
      std::size_t lo = b, hi = b;
      // NaN never wins a comparison, so it is neither min nor max unless the bucket is all NaN.
      for (std::size_t i = b + 1; i < e; ++i) {
        if (ch[i] < ch[lo] || std::isnan(ch[lo])) lo = i;
        if (ch[i] > ch[hi] || std::isnan(ch[hi])) hi = i;
      }
      rows.push_back(lo);
      rows.push_back(hi);
    }
  }
  rows.push_back(n - 1);
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  return rows;
}

void keep_rows(TraceTable& table, const std::vector<std::size_t>& rows) {
  for (auto& col : table.columns) {
    std::vector<double> kept(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) kept[i] = col[rows[i]];
    col.swap(kept);
  }
  table.decimated = true;
}

void decimate(TraceTable& table, std::size_t max_points) {
  const std::size_t n = table.rows();
  if (max_points == 0 || n <= max_points) return;
  std::vector<std::span<const double>> channels;
  for (std::size_t i = 0; i < table.names.size(); ++i)
    if (table.names[i] != "t") channels.emplace_back(table.columns[i]);
  keep_rows(table, minmax_rows(channels, n, max_points));
}

void append_json_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

void append_json_string(std::string& out, std::string_view s) {
  out.push_back('"');
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(static_cast<char>(c));
    } else if (c < 0x20) {
      static const char* hex = "0123456789abcdef";
      out += "\\u00";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  out.push_back('"');
}

namespace {
// A large text made of pieces (a full trace: 220,000 numbers for a 10 s run at 5 kHz with 4
// channels), formatted into buffers of their own on the large-answer pool's idle threads
// (http::WorkPool::parallel_for) and joined in order, so the text is the one a single pass
// writes. The pieces are formatted kRoundPieces at a time and appended (their buffers given back)
// before the next round: an answer holds its own text and at most kRoundPieces pieces (6.5 MB),
// never all of its pieces besides itself. The answer has room for every number at its longest
// from the start (pages never written are never mapped), so it is never moved. The buffers, and
// the answer, come from http::BufferPool (pages already mapped).
constexpr std::size_t kPieceValues = 32768;  // numbers per piece at most
constexpr std::size_t kRoundPieces = 8;      // pieces formatted at once (a 220,000-number answer: one round)

struct Piece {
  std::size_t column = 0, begin = 0, end = 0;  // what it holds: rows [begin, end) (of `column`)
  std::size_t room = 0;                        // bytes it may need
  std::string text;                            // [0, size) written; kept at its full size for reuse
  std::size_t size = 0;
};

// [0, n) cut into pieces of equal size, at most `most` each.
void cut(std::vector<Piece>& pieces, std::size_t column, std::size_t n, std::size_t most) {
  const std::size_t m = (n + most - 1) / most;
  for (std::size_t j = 0; j < m; ++j) pieces.push_back({column, n * j / m, n * (j + 1) / m, 0, {}, 0});
}

// write(piece, p, texts) writes a piece at p (piece.room of room) and returns the text's end;
// emit(piece) then takes its text, in order, round by round; its buffer goes back to the pool.
template <class Write, class Emit>
void format_pieces(std::vector<Piece>& pieces, std::size_t values, const Write& write, const Emit& emit) {
  auto& buffers = http::BufferPool::shared();
  const auto format = [&](std::size_t k) {
    thread_local json::NumberTexts texts;
    Piece& piece = pieces[k];
    piece.text = buffers.take(piece.room);
    if (piece.text.size() < piece.room) piece.text.resize(piece.room);  // a kept buffer is already sized
    piece.size = static_cast<std::size_t>(write(piece, piece.text.data(), texts) - piece.text.data());
  };
  const bool parallel = values > 2 * kPieceValues;
  for (std::size_t first = 0; first < pieces.size(); first += kRoundPieces) {
    const std::size_t n = std::min(kRoundPieces, pieces.size() - first);
    if (parallel) {
      http::WorkPool::parallel_for(n, [&](std::size_t k) { format(first + k); });
    } else {
      for (std::size_t k = 0; k < n; ++k) format(first + k);
    }
    for (std::size_t k = first; k < first + n; ++k) {
      emit(pieces[k]);
      buffers.give(std::move(pieces[k].text));
      pieces[k].text = std::string();
    }
  }
}

// Makes room for `more` bytes after `out`, in a kept buffer when that is large.
void make_room(std::string& out, std::size_t more) {
  if (out.size() + more <= out.capacity()) return;
  std::string kept = http::BufferPool::shared().take(out.size() + more);
  kept.assign(out);
  out.swap(kept);
}
}  // namespace

void append_columns_json(std::string& out, const TraceTable& table) {
  std::vector<Piece> pieces;
  std::size_t values = 0;
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    values += table.columns[c].size();
    cut(pieces, c, table.columns[c].size(), kPieceValues);
  }
  for (auto& piece : pieces) piece.room = (piece.end - piece.begin) * (json::kMaxNumberChars + 1);
  std::size_t most = 2 + 16;  // braces, and a few bytes for the caller's closing ones
  for (const auto& name : table.names) most += name.size() * 6 + 6;  // escaped name, quotes, ":[],"
  for (const auto& piece : pieces) most += piece.room;
  make_room(out, most);
  out.push_back('{');
  std::size_t opened = 0;  // columns opened so far
  const auto end_column = [&] {
    if (out.back() == ',') out.pop_back();  // the last value's comma
    out.push_back(']');
  };
  const auto open_through = [&](std::size_t column) {  // columns of no rows are opened (and closed) too
    for (; opened <= column; ++opened) {
      if (opened) {
        end_column();
        out.push_back(',');
      }
      append_json_string(out, table.names[opened]);
      out += ":[";
    }
  };
  format_pieces(
      pieces, values,
      [&](const Piece& piece, char* p, json::NumberTexts& texts) {
        const double* col = table.columns[piece.column].data();
        for (std::size_t i = piece.begin; i < piece.end; ++i) {
          p = texts.write_json(p, col[i]);
          *p++ = ',';
        }
        return p;
      },
      [&](const Piece& piece) {
        open_through(piece.column);
        out.append(piece.text.data(), piece.size);
      });
  if (!table.names.empty()) {
    open_through(table.names.size() - 1);
    end_column();
  }
  out.push_back('}');
}

std::string channel_unit(const std::string& name) {
  if (name == "t") return "s";
  if (name == "xd" || name == "x" || name == "x_true" || name == "e" || name == "d") return "um";
  if (name == "u") return "V";
  return "";  // a controller internal: its descriptor knows (the controller registry)
}

std::string to_csv(const TraceTable& table, const TraceMeta* meta) {
  std::ostringstream head;
  if (meta) {
    // One line each; JSON texts hold no newline (dump() without indent).
    head << "# pealab run " << meta->id << "\n# name: " << meta->name << "\n# units:";
    for (std::size_t i = 0; i < table.names.size(); ++i)
      head << ' ' << table.names[i] << '=' << (i < meta->units.size() && !meta->units[i].empty() ? meta->units[i] : "-");
    head << "\n# config: " << meta->config_json << "\n# metrics: " << meta->metrics_json << '\n';
  }
  head << json::csv_header(table.names);
  std::vector<std::span<const double>> cols;
  for (const auto& c : table.columns) cols.emplace_back(c);
  // As many rows as the shortest column (as write_csv): a column is never read beyond its end.
  std::size_t rows = cols.empty() ? 0 : cols[0].size();
  for (const auto& c : cols) rows = std::min(rows, c.size());
  const std::size_t channels = std::max<std::size_t>(1, cols.size());
  std::vector<Piece> pieces;
  cut(pieces, 0, rows, std::max<std::size_t>(1, kPieceValues / channels));
  for (auto& piece : pieces) piece.room = json::csv_rows_room(piece.end - piece.begin, cols.size());
  std::string out = head.str();
  std::size_t most = 0;
  for (const auto& piece : pieces) most += piece.room;
  make_room(out, most);
  format_pieces(
      pieces, rows * channels,
      [&](const Piece& piece, char* p, json::NumberTexts& texts) {
        return json::write_csv_rows(p, cols, piece.begin, piece.end, texts);
      },
      [&](const Piece& piece) { out.append(piece.text.data(), piece.size); });
  return out;
}

namespace {
// MATLAB variable names: a letter, then letters, digits, underscores; at most 63 characters.
std::string matlab_name(const std::string& s) {
  std::string o;
  for (char c : s) o.push_back(std::isalnum(static_cast<unsigned char>(c)) ? c : '_');
  if (o.empty() || !std::isalpha(static_cast<unsigned char>(o[0]))) o = "ch_" + o;
  return o.substr(0, 63);
}
}  // namespace

namespace {
matvar_t* mat_text(const char* name, const std::string& text) {
  std::size_t dims[2] = {1, text.size()};
  return Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UINT8, 2, dims, const_cast<char*>(text.data()), 0);
}
matvar_t* mat_number(const char* name, double v) {
  std::size_t dims[2] = {1, 1};
  return Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &v, 0);  // copies v
}
// struct with one field per (name, value); values are created matvars (owned by the struct).
matvar_t* mat_struct(const char* name, const std::vector<std::pair<std::string, matvar_t*>>& fields) {
  std::vector<const char*> names;
  for (const auto& f : fields) names.push_back(f.first.c_str());
  std::size_t dims[2] = {1, 1};
  matvar_t* s = Mat_VarCreateStruct(name, 2, dims, names.data(), static_cast<unsigned>(names.size()));
  if (!s) return nullptr;
  for (const auto& f : fields) Mat_VarSetStructFieldByName(s, f.first.c_str(), 0, f.second);
  return s;
}
// A column cell array of the given matvars (owned by the cell): a cellstr for strings.
matvar_t* mat_cell(const char* name, std::vector<matvar_t*> items) {
  std::size_t dims[2] = {items.size(), items.empty() ? std::size_t{0} : std::size_t{1}};
  return Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, dims, items.empty() ? nullptr : items.data(), 0);  // copies the pointers
}
// JSON as MATLAB reads it (as jsondecode would): an object a struct (names made valid), a number
// list a column vector, a string list a cellstr, null NaN, true/false 1/0.
matvar_t* mat_from_json(const std::string& name, const nlohmann::json& v) {
  if (v.is_object()) {
    std::vector<std::pair<std::string, matvar_t*>> fields;
    for (const auto& [k, x] : v.items()) fields.emplace_back(matlab_name(k), mat_from_json(matlab_name(k), x));
    return mat_struct(name.c_str(), fields);
  }
  if (v.is_string()) return mat_text(name.c_str(), v.get<std::string>());
  if (v.is_array()) {
    const bool numbers = !v.empty() && std::all_of(v.begin(), v.end(), [](const auto& x) { return x.is_number() || x.is_null(); });
    if (numbers) {
      std::vector<double> col;
      for (const auto& x : v) col.push_back(x.is_number() ? x.get<double>() : NAN);
      std::size_t dims[2] = {col.size(), 1};
      return Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, col.data(), 0);  // copies col
    }
    std::vector<matvar_t*> items;
    for (const auto& x : v) items.push_back(mat_from_json("", x));
    return mat_cell(name.c_str(), std::move(items));
  }
  if (v.is_boolean()) return mat_number(name.c_str(), v.get<bool>() ? 1.0 : 0.0);
  return mat_number(name.c_str(), v.is_number() ? v.get<double>() : NAN);
}
}  // namespace

std::optional<std::string> to_mat(const TraceTable& table, bool v73, std::string& error, const TraceMeta* meta) {
  // matio writes files only: write a private temporary file, read it back, remove it.
  std::string path = (std::filesystem::temp_directory_path() / "pealab-mat-XXXXXX").string();
  const int fd = mkstemp(path.data());
  if (fd < 0) {
    error = "cannot create a temporary file";
    return std::nullopt;
  }
  close(fd);
  struct Remove {
    std::string p;
    ~Remove() { std::remove(p.c_str()); }
  } remove_later{path};
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, v73 ? MAT_FT_MAT73 : MAT_FT_MAT5);
  if (!mat) {
    error = v73 ? "this matio cannot write MATLAB v7.3 files" : "matio could not create the file";
    return std::nullopt;
  }
  bool ok = true;
  for (std::size_t i = 0; i < table.names.size() && ok; ++i) {
    std::size_t dims[2] = {table.columns[i].size(), 1};
    // matio does not modify the data it writes; the cast is its C API.
    matvar_t* var = Mat_VarCreate(matlab_name(table.names[i]).c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                                  const_cast<double*>(table.columns[i].data()), MAT_F_DONT_COPY_DATA);
    ok = var && Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE) == 0;
    if (var) Mat_VarFree(var);
  }
  if (ok && meta) {
    // channels: a cellstr (the names as recorded; the variables carry MATLAB-valid names);
    // metrics: every field of the stored metrics, diagnostics as a struct.
    std::vector<std::pair<std::string, matvar_t*>> units, top;
    std::vector<matvar_t*> channels;
    for (std::size_t i = 0; i < table.names.size(); ++i) {
      const std::string n = matlab_name(table.names[i]);
      units.emplace_back(n, mat_text(n.c_str(), i < meta->units.size() ? meta->units[i] : ""));
      channels.push_back(mat_text("", table.names[i]));
    }
    auto m = nlohmann::json::parse(meta->metrics_json, nullptr, false);
    if (!m.is_object()) m = nlohmann::json::object();
    top.emplace_back("run_id", mat_number("run_id", static_cast<double>(meta->id)));
    top.emplace_back("name", mat_text("name", meta->name));
    top.emplace_back("channels", mat_cell("channels", std::move(channels)));
    top.emplace_back("units", mat_struct("units", units));
    top.emplace_back("metrics", mat_from_json("metrics", m));
    top.emplace_back("config_json", mat_text("config_json", meta->config_json));
    top.emplace_back("metrics_json", mat_text("metrics_json", meta->metrics_json));
    matvar_t* st = mat_struct("pealab", top);
    ok = st && Mat_VarWrite(mat, st, MAT_COMPRESSION_NONE) == 0;
    if (st) Mat_VarFree(st);
  }
  Mat_Close(mat);
  if (!ok) {
    error = "matio could not write a variable";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

}  // namespace pealab::api
