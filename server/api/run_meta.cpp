#include "api/run_meta.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <set>

#include "api/errors.hpp"
#include "api/query.hpp"
#include "control/controller.hpp"
#include "experiment/run_diagnostics.hpp"
#include "json/diagnostics_json.hpp"
#include "json/experiment_schema.hpp"

namespace pealab::api {

using Json = nlohmann::json;

namespace {

// Tags are short labels users type and filter by: printable, no comma (the filter's separator).
void check_tag(const std::string& t, const std::string& field) {
  if (t.empty() || t.size() > db::kMaxTagLength)
    throw ApiError(400, "a tag is 1 to " + std::to_string(db::kMaxTagLength) + " characters, got " +
                            std::to_string(t.size()),
                   field);
  for (unsigned char c : t)
    if (c < 0x20 || c == 0x7f || c == ',')
      throw ApiError(400, "a tag holds no comma and no control character", field);
  if (t.front() == ' ' || t.back() == ' ')
    throw ApiError(400, "a tag has no leading or trailing space (a filter could not name it)", field);
}

std::string joined(const std::set<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// The names a condition may use, from the one vocabulary each: the metric names GET /api/schema
// serves, the diagnostics' numbers, the top-level fields of an experiment, and the parameters of
// the registered controllers (built-ins and plugins). A misspelt name would match no run at all,
// which reads as "no such runs": it is refused instead.
const std::set<std::string>& metric_names() {
  static const std::set<std::string> names = [] {
    std::set<std::string> s;
    const Json schema = json::schema_json();  // held: the loop must not range over a temporary
    for (const auto& m : schema.at("metric_names")) s.insert(m.at("name").get<std::string>());
    return s;
  }();
  return names;
}
const std::set<std::string>& diagnostic_names() {
  static const std::set<std::string> names = [] {
    std::set<std::string> s;
    const Json d = json::to_json(RunDiagnostics{});
    for (const auto& [k, v] : d.items())
      if (v.is_number()) s.insert(k);
    return s;
  }();
  return names;
}
const std::set<std::string>& experiment_keys() {
  static const std::set<std::string> names = [] {
    std::set<std::string> s;
    const Json schema = json::schema_json();
    for (const auto& [k, v] : schema.at("default_experiment").items()) s.insert(k);
    return s;
  }();
  return names;
}
std::set<std::string> param_names() {
  std::set<std::string> s;
  for (const auto& c : controller_registry())
    for (const auto& p : c.schema) s.insert(std::string(p.name));
  return s;
}

// The first key of a path ("reference" of "reference.tones[0].frequency").
std::string head_key(const std::string& path) { return path.substr(0, path.find_first_of(".[")); }

void check_known(const std::string& path) {
  if (path.rfind("metrics.diagnostics.", 0) == 0) {
    const std::string name = path.substr(20);
    if (!diagnostic_names().count(name))
      throw ApiError(400, "'" + path + "': no diagnostic '" + name + "' (known: " + joined(diagnostic_names()) + ")",
                     "where");
  } else if (path.rfind("metrics.", 0) == 0) {
    const std::string name = path.substr(8);
    if (!metric_names().count(name))
      throw ApiError(400, "'" + path + "': no metric '" + name + "' (known: " + joined(metric_names()) +
                              ", diagnostics.NAME)",
                     "where");
  } else if (path.rfind("params.", 0) == 0) {
    const std::string name = path.substr(7);
    const auto known = param_names();
    if (!known.count(name))
      throw ApiError(400, "'" + path + "': no controller has a parameter '" + name + "' (known: " + joined(known) + ")",
                     "where");
  } else if (path.rfind("config.", 0) == 0) {
    const std::string key = head_key(path.substr(7));
    if (!experiment_keys().count(key))
      throw ApiError(400, "'" + path + "': an experiment has no field '" + key + "' (known: " + joined(experiment_keys()) +
                              ")",
                     "where");
  }
}

const char* const kWhereHelp =
    "expected PATH OP VALUE, e.g. metrics.e_rms<0.01 or params.kp>=1: PATH metrics.NAME, params.NAME or "
    "config.PATH; OP one of < <= > >= = !=; VALUE a number (a text with = and !=)";

// "a.b[2].c": keys of letters, digits and _, optional [N] indexes.
bool valid_path(const std::string& p) {
  if (p.empty() || p.size() > 200) return false;
  bool start = true;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const char c = p[i];
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      start = false;
    } else if (c == '.' && !start) {
      start = true;
    } else if (c == '[' && !start) {
      const std::size_t j = p.find(']', i);
      if (j == std::string::npos || j == i + 1) return false;
      for (std::size_t k = i + 1; k < j; ++k)
        if (!std::isdigit(static_cast<unsigned char>(p[k]))) return false;
      i = j;
    } else {
      return false;
    }
  }
  return !start;
}

db::RunCondition parse_condition(std::string text) {
  while (!text.empty() && text.front() == ' ') text.erase(0, 1);
  while (!text.empty() && text.back() == ' ') text.pop_back();
  const std::size_t at = text.find_first_of("<>=!");
  if (at == std::string::npos || at == 0) throw ApiError(400, "'" + text + "': " + kWhereHelp, "where");
  std::string op = text.substr(at, text.size() > at + 1 && text[at + 1] == '=' ? 2 : 1);
  // Only the store's operators ("==", "=<", "!" are not); a value starting with an operator
  // character is a misspelt operator ("<<1", "=>1"), not a text.
  if (std::find(db::kConditionOps.begin(), db::kConditionOps.end(), op) == db::kConditionOps.end())
    throw ApiError(400, "'" + text + "': unknown operator '" + op + "' (" + kWhereHelp + ")", "where");
  std::string path = text.substr(0, at), value = text.substr(at + op.size());
  while (!path.empty() && path.back() == ' ') path.pop_back();
  while (!value.empty() && value.front() == ' ') value.erase(0, 1);
  if (!value.empty() && std::string_view("<>=!").find(value.front()) != std::string_view::npos)
    throw ApiError(400, "'" + text + "': unknown operator '" + op + value.front() + "' (" + kWhereHelp + ")", "where");
  db::RunCondition c;
  c.op = op;
  if (path.rfind("metrics.", 0) == 0) {
    c.source = db::RunCondition::Source::kMetrics;
    c.path = "$." + path.substr(8);
  } else if (path.rfind("params.", 0) == 0) {
    c.source = db::RunCondition::Source::kConfig;
    c.path = "$.controller.params." + path.substr(7);
  } else if (path.rfind("config.", 0) == 0) {
    c.source = db::RunCondition::Source::kConfig;
    c.path = "$." + path.substr(7);
  } else {
    throw ApiError(400, "'" + path + "': a condition's path starts with metrics., params. or config. (" + kWhereHelp + ")",
                   "where");
  }
  if (!valid_path(c.path.substr(2))) throw ApiError(400, "'" + path + "' is not a field path (" + kWhereHelp + ")", "where");
  check_known(path);
  if (value.empty()) throw ApiError(400, "'" + text + "' has no value (" + kWhereHelp + ")", "where");
  double x = 0;
  const auto res = std::from_chars(value.data(), value.data() + value.size(), x);
  if (res.ec == std::errc() && res.ptr == value.data() + value.size() && std::isfinite(x)) {
    c.number = x;
  } else if (op == "=" || op == "!=") {
    c.text = value;
  } else {
    throw ApiError(400, "'" + text + "': " + op + " compares numbers, got '" + value + "'", "where");
  }
  return c;
}

}  // namespace

RunMetaPatch parse_run_meta(const Json& body) {
  if (!body.is_object()) throw ApiError(400, "expected an object {\"tags\": [...], \"note\": \"...\"}");
  RunMetaPatch p;
  for (const auto& [key, v] : body.items()) {
    if (key == "tags") {
      if (!v.is_array()) throw ApiError(400, "expected a list of tags, got " + std::string(v.type_name()), "tags");
      if (v.size() > db::kMaxTags)
        throw ApiError(400, "at most " + std::to_string(db::kMaxTags) + " tags, got " + std::to_string(v.size()), "tags");
      std::vector<std::string> tags;
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string field = "tags[" + std::to_string(i) + "]";
        if (!v[i].is_string()) throw ApiError(400, "expected a string, got " + std::string(v[i].type_name()), field);
        check_tag(v[i].get<std::string>(), field);
        tags.push_back(v[i].get<std::string>());
      }
      p.tags = std::move(tags);
    } else if (key == "note") {
      if (!v.is_string()) throw ApiError(400, "expected a string, got " + std::string(v.type_name()), "note");
      const std::string note = v.get<std::string>();
      if (note.size() > db::kMaxNoteLength)
        throw ApiError(400, "a note is at most " + std::to_string(db::kMaxNoteLength) + " bytes, got " +
                                std::to_string(note.size()),
                       "note");
      for (unsigned char c : note)
        if ((c < 0x20 && c != '\n' && c != '\t') || c == 0x7f)
          throw ApiError(400, "a note is text: no control character but newline and tab", "note");
      p.note = note;
    } else {
      throw ApiError(400, "unknown field (allowed: tags, note)", key);
    }
  }
  if (!p.tags && !p.note) throw ApiError(400, "give \"tags\" (a list) and/or \"note\" (a text)");
  return p;
}

void add_run_filters(const http::Request& req, db::RunFilter& f) {
  if (const std::string* v = query_value(req, "tag"); v && !v->empty()) {
    f.tags = split_list(*v);
    if (f.tags.size() > db::kMaxFilterTags)
      throw ApiError(400, "at most " + std::to_string(db::kMaxFilterTags) + " tags in one filter, got " +
                              std::to_string(f.tags.size()),
                     "tag");
    for (const auto& t : f.tags) check_tag(t, "tag");
  }
  if (const std::string* v = query_value(req, "where"); v && !v->empty()) {
    const auto parts = split_list(*v);
    if (parts.size() > db::kMaxConditions)
      throw ApiError(400, "at most " + std::to_string(db::kMaxConditions) + " conditions, got " +
                              std::to_string(parts.size()),
                     "where");
    for (const auto& part : parts) f.where.push_back(parse_condition(part));
  }
}

}  // namespace pealab::api
