#include "api/route_table.hpp"

#include <stdexcept>

namespace pealab::api {

void Routes::group(std::string tag, std::string description) {
  for (const auto& g : groups_)
    if (g.tag == tag) {
      current_tag_ = std::move(tag);
      return;
    }
  groups_.push_back({tag, std::move(description)});
  current_tag_ = std::move(tag);
}

void Routes::add(Operation op, http::Handler handler) {
  for (const auto& o : operations_)
    if (o.id == op.id || (o.method == op.method && o.path == op.path))
      throw std::logic_error("route declared twice: " + op.method + " " + op.path + " (" + op.id + ")");
  if (op.tag.empty()) op.tag = current_tag_;
  router_.add(op.method, op.path, std::move(handler), op.lane);
  operations_.push_back(std::move(op));
}

void Routes::add_stream(Operation op, http::Handler handler, StreamOpener open) {
  op.websocket = true;
  openers_.emplace_back(op.path, std::move(open));
  add(std::move(op), std::move(handler));
}

void Routes::schema(const std::string& name, nlohmann::json schema) {
  auto [it, added] = schemas_.emplace(name, schema);
  if (!added && it->second != schema) throw std::logic_error("component schema " + name + " declared twice, differently");
}

void Routes::schema(const std::string& name, std::function<nlohmann::json()> make) {
  schema(name, make());
  made_.emplace_back(name, std::move(make));
}

void Routes::refresh_schemas() {
  for (const auto& [name, make] : made_) schemas_[name] = make();
}

const Operation* Routes::find(const std::string& method, const std::string& path) const {
  const http::Route* route = nullptr;
  http::PathParams params;
  if (router_.match(method, path, route, params) != http::Router::Match::kFound) return nullptr;
  // The router holds the routes in the order they were added, as operations_ does.
  const auto i = static_cast<std::size_t>(route - router_.routes().data());
  return i < operations_.size() ? &operations_[i] : nullptr;
}

const StreamOpener* Routes::opener(const std::string& pattern) const {
  for (const auto& [p, o] : openers_)
    if (p == pattern) return &o;
  return nullptr;
}

Operation& Operation::fails(unsigned status, std::string text) {
  replies.push_back({status, std::move(text), ref("Error"), "application/json"});
  return *this;
}

nlohmann::json ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

nlohmann::json schema(std::string_view json_text) { return nlohmann::json::parse(json_text); }

}  // namespace pealab::api
