#include "json/json_body.hpp"

#include <cctype>
#include <set>
#include <string>
#include <vector>

namespace pealab::json {

namespace {

using nlohmann::json;

// Forwards every SAX event to nlohmann's DOM builder and keeps the path of the current value.
class PathTrackingSax {
 public:
  explicit PathTrackingSax(json& result) : dom_(result, true) {}

  bool null() { return value(dom_.null()); }
  bool boolean(bool v) { return value(dom_.boolean(v)); }
  bool number_integer(json::number_integer_t v) { return value(dom_.number_integer(v)); }
  bool number_unsigned(json::number_unsigned_t v) { return value(dom_.number_unsigned(v)); }
  bool number_float(json::number_float_t v, const json::string_t& s) { return value(dom_.number_float(v, s)); }
  bool string(json::string_t& v) { return value(dom_.string(v)); }
  bool binary(json::binary_t& v) { return value(dom_.binary(v)); }
  bool start_object(std::size_t n) {
    check_depth();
    frames_.push_back({false, 0, {}, false, {}});
    return dom_.start_object(n);
  }
  bool key(json::string_t& k) {
    // A key given twice is refused: parsers disagree on which one counts (nlohmann keeps the
    // last, others the first), so a check and the use could read different values.
    auto& seen = frames_.back().keys;
    frames_.back().key = k;
    frames_.back().has_key = true;
    if (!seen.insert(k).second)
      throw ConfigError(path(), "duplicate key " + quoted(k) + " (each key of an object may appear once)");
    return dom_.key(k);
  }
  bool end_object() {
    frames_.pop_back();
    return value(dom_.end_object());
  }
  bool start_array(std::size_t n) {
    check_depth();
    frames_.push_back({true, 0, {}, false, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    frames_.pop_back();
    return value(dom_.end_array());
  }
  bool parse_error(std::size_t position, const std::string& last_token, const nlohmann::detail::exception& ex) {
    std::string msg = "invalid JSON at byte " + std::to_string(position) + ": " + ex.what();
    // The token that broke: the trailing run of letters (maybe after a minus) of what was read.
    std::size_t b = last_token.size();
    while (b > 0 && std::isalpha(static_cast<unsigned char>(last_token[b - 1]))) --b;
    std::string word = last_token.substr(b);
    for (auto& c : word) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!word.empty() && (std::string("nan").rfind(word, 0) == 0 || std::string("infinity").rfind(word, 0) == 0))
      msg += " (NaN and Infinity are not JSON numbers; send a finite number or leave the field out)";
    throw ConfigError(path(), msg);
  }

 private:
  struct Frame {
    bool array;
    std::size_t index;
    std::string key;
    bool has_key;
    std::set<std::string> keys;  // of an object (a set: a body of 50k keys must not cost n^2)
  };

  static std::string quoted(const std::string& k) { return json(k).dump(-1, ' ', false, json::error_handler_t::replace); }

  // Deep nesting is refused while parsing: recursive copies and dumps of a 100k-deep value
  // would overflow the stack. No pealab document nests deeper than a few levels.
  void check_depth() const {
    if (frames_.size() >= kMaxJsonDepth)
      throw ConfigError(path(), "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }

  bool value(bool ok) {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
    return ok;
  }

  std::string path() const {
    std::string p;
    for (const auto& f : frames_) {
      if (f.array) {
        p += "[" + std::to_string(f.index) + "]";
      } else if (f.has_key) {
        if (!p.empty()) p += ".";
        p += f.key;
      }
    }
    return p;
  }

  nlohmann::detail::json_sax_dom_parser<json> dom_;
  std::vector<Frame> frames_;
};

}  // namespace

nlohmann::json parse_body(std::string_view text) {
  json result;
  PathTrackingSax sax(result);
  json::sax_parse(text.begin(), text.end(), &sax);
  return result;
}

}  // namespace pealab::json
