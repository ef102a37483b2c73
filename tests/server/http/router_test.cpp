// The router and request-target parsing, without sockets.
#include "http/router.hpp"

#include <gtest/gtest.h>

using namespace pealab::http;

namespace {
Response call(const Router& r, const std::string& method, const std::string& target) {
  Request req;
  req.method = method;
  req.target = target;
  EXPECT_TRUE(parse_target(target, req.path, req.query));
  Response out;
  r.dispatch(req, [&](Response res) { out = std::move(res); });
  return out;
}
}  // namespace

TEST(ParseTarget, DecodesPathAndQuery) {
  std::string path;
  std::map<std::string, std::string> q;
  ASSERT_TRUE(parse_target("/api/runs?q=sine%201+Hz&limit=5&flag&x=a%2Cb", path, q));
  EXPECT_EQ(path, "/api/runs");
  EXPECT_EQ(q["q"], "sine 1 Hz");
  EXPECT_EQ(q["limit"], "5");
  EXPECT_EQ(q.count("flag"), 1u);
  EXPECT_EQ(q["x"], "a,b");
  ASSERT_TRUE(parse_target("/a%20b", path, q));
  EXPECT_EQ(path, "/a b");
  EXPECT_TRUE(q.empty());
}

TEST(ParseTarget, RefusesBadEscapesAndNul) {
  std::string path;
  std::map<std::string, std::string> q;
  EXPECT_FALSE(parse_target("/a%2", path, q));
  EXPECT_FALSE(parse_target("/a%zz", path, q));
  EXPECT_FALSE(parse_target("/a%00b", path, q));
  EXPECT_FALSE(parse_target("relative", path, q));
  EXPECT_FALSE(parse_target("/x?k=%", path, q));
}

TEST(Router, MatchesPlaceholdersAndMethods) {
  Router r;
  r.add("GET", "/api/runs/{id}", [](const Request&, const PathParams& p, Respond done) {
    done(Response::json(200, {{"id", p.at("id")}}));
  });
  r.add("DELETE", "/api/runs/{id}", [](const Request&, const PathParams&, Respond done) { done(Response::json(204, {})); });
  r.add("GET", "/api/runs/{id}/trace", [](const Request&, const PathParams& p, Respond done) {
    done(Response::json(200, {{"trace", p.at("id")}}));
  });
  EXPECT_EQ(call(r, "GET", "/api/runs/12").body, R"({"id":"12"})");
  EXPECT_EQ(call(r, "GET", "/api/runs/7/trace?x=1").body, R"({"trace":"7"})");
  EXPECT_EQ(call(r, "HEAD", "/api/runs/12").status, 200u) << "HEAD is answered like GET";
  const auto not_allowed = call(r, "PATCH", "/api/runs/12");
  EXPECT_EQ(not_allowed.status, 405u);
  ASSERT_EQ(not_allowed.headers.size(), 1u);
  EXPECT_EQ(not_allowed.headers[0].second, "GET, DELETE");
  EXPECT_EQ(call(r, "GET", "/api/runs/12/").status, 404u) << "no trailing-slash aliases";
  EXPECT_EQ(call(r, "GET", "/api/runs").status, 404u);
  EXPECT_EQ(call(r, "GET", "/api/runs/1/trace/x").status, 404u);
}

TEST(Response, ErrorShape) {
  EXPECT_EQ(Response::error(400, "bad", "reference.frequency").body, R"({"error":"bad","field":"reference.frequency"})");
  EXPECT_EQ(Response::error(404, "none").body, R"({"error":"none"})");
}
