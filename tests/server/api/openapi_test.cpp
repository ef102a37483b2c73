// /api/openapi.json lists exactly the router's routes (every method of every path), and every
// $ref in it resolves.
#include <gtest/gtest.h>

#include <functional>
#include <set>

#include "api/api.hpp"
#include "api/routes.hpp"
#include "studies/study_manager.hpp"
#include "studies/tune_manager.hpp"
#include "db/temp_db.hpp"

using namespace pealab;
using Json = nlohmann::json;

namespace {
// "/api/runs/{id}/trace" in both (OpenAPI uses the same placeholder syntax as the router).
std::set<std::string> router_routes(const http::Router& r) {
  std::set<std::string> out;
  for (const auto& route : r.routes()) {
    std::string m = route.method;
    for (auto& c : m) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out.insert(m + " " + route.pattern);
  }
  return out;
}

std::set<std::string> document_routes(const Json& doc) {
  std::set<std::string> out;
  for (const auto& [path, item] : doc.at("paths").items())
    for (const auto& [method, op] : item.items())
      if (method != "parameters" && method != "summary" && method != "description") out.insert(method + " " + path);
  return out;
}

void check_refs(const Json& doc, const Json& node, const std::string& where) {
  if (node.is_object()) {
    if (auto it = node.find("$ref"); it != node.end()) {
      const std::string ref = *it;
      ASSERT_EQ(ref.rfind("#/", 0), 0u) << where;
      EXPECT_NO_THROW((void)doc.at(Json::json_pointer(ref.substr(1)))) << "unresolved " << ref << " at " << where;
    }
    for (const auto& [k, v] : node.items()) check_refs(doc, v, where + "/" + k);
  } else if (node.is_array()) {
    for (std::size_t i = 0; i < node.size(); ++i) check_refs(doc, node[i], where + "/" + std::to_string(i));
  }
}
}  // namespace

class OpenApiTest : public ::testing::Test {
 protected:
  test::TempDb tmp;
  db::RunStore store{tmp.path()};
  runs::RunManager manager{store, {}};
  // With the study and tuning managers, as `pealab serve` builds it.
  studies::StudyManager studies{store, manager, tmp.path(), {}};
  studies::TuneManager tune{store, manager, tmp.path(), {}};
  api::Deps deps{store, manager, api::ApiOptions{}, &studies, &tune};
  api::Api api{api::ApiOptions{}, api::lab_routes(deps)};

  Json fetch() {
    http::Request req;
    req.path = req.target = "/api/openapi.json";
    req.host = "127.0.0.1:8080";
    http::Response res;
    api.handle(req, [&](http::Response r) { res = std::move(r); });
    EXPECT_EQ(res.status, 200u);
    return Json::parse(res.body);
  }
};

TEST_F(OpenApiTest, ListsExactlyTheRoutes) {
  const Json doc = fetch();
  const auto in_router = router_routes(api.router()), in_doc = document_routes(doc);
  for (const auto& r : in_router) EXPECT_TRUE(in_doc.count(r)) << "route missing from openapi.json: " << r;
  for (const auto& r : in_doc) EXPECT_TRUE(in_router.count(r)) << "openapi.json documents a route the server lacks: " << r;
  EXPECT_GE(in_router.size(), 17u);
}

TEST_F(OpenApiTest, IsOpenApi3WithResolvableRefsAndOurVersion) {
  const Json doc = fetch();
  EXPECT_EQ(doc.at("openapi").get<std::string>().substr(0, 2), "3.");
  EXPECT_EQ(doc.at("info").at("version"), PEALAB_VERSION);
  check_refs(doc, doc, "");
  // Every operation declares each of its path's placeholders as a path parameter, has an
  // operationId and a summary, and answers at least one success.
  for (const auto& [path, item] : doc.at("paths").items())
    for (const auto& [method, op] : item.items()) {
      for (std::size_t i = path.find('{'); i != std::string::npos; i = path.find('{', i + 1)) {
        const std::string name = path.substr(i + 1, path.find('}', i) - i - 1);
        bool declared = false;
        for (const auto& p : op.value("parameters", Json::array()))
          declared = declared || (p.value("in", "") == "path" && p.value("name", "") == name && p.value("required", false));
        EXPECT_TRUE(declared) << method << " " << path << ": {" << name << "}";
      }
      EXPECT_FALSE(op.value("operationId", "").empty()) << method << " " << path;
      EXPECT_FALSE(op.value("summary", "").empty()) << method << " " << path;
      bool success = false;
      for (const auto& [status, r] : op.at("responses").items()) success = success || status[0] == '2' || status == "101";
      EXPECT_TRUE(success) << method << " " << path;
    }
}
