#include "gannet/web/json_body.hpp"

#include <gtest/gtest.h>

#include "gannet/web/auth.hpp"
#include "gannet/web/http.hpp"
#include "gannet/web/router.hpp"

namespace gannet::web {
namespace {

using nlohmann::json;

std::string nested(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

TEST(JsonBody, DepthCountsArraysAndObjectsButNotStrings) {
  // Three levels of brackets, the rest inside strings (one with an escaped quote).
  EXPECT_TRUE(std::holds_alternative<json>(parse_json_body(R"({"a": [1, {"b": "[[[[{{{", "c": "\"[[["}]})", 3)));
  EXPECT_TRUE(std::holds_alternative<Response>(parse_json_body(R"({"a": [1, {"b": [0]}]})", 3)));
}

TEST(JsonBody, AcceptsTheDepthLimitAndRefusesOneDeeper) {
  EXPECT_TRUE(std::holds_alternative<json>(parse_json_body(nested(64), 64)));
  const auto too_deep = parse_json_body(nested(65), 64);
  ASSERT_TRUE(std::holds_alternative<Response>(too_deep));
  const auto& r = std::get<Response>(too_deep);
  EXPECT_EQ(r.status, 400u);
  EXPECT_EQ(json::parse(r.body)["error"]["code"], "bad_json");
}

TEST(JsonBody, MalformedJsonIsBadJsonWithItsBytePosition) {
  const auto bad = parse_json_body(R"({"plan_id": )", 64);
  ASSERT_TRUE(std::holds_alternative<Response>(bad));
  const auto j = json::parse(std::get<Response>(bad).body);
  EXPECT_EQ(j["error"]["code"], "bad_json");
  EXPECT_TRUE(j["error"]["details"][0].contains("byte"));
}

TEST(JsonBody, EmptyBodyIsAllowedOnlyWhenAsked) {
  EXPECT_TRUE(std::holds_alternative<Response>(parse_json_body("  ", 64)));
  const auto empty = parse_json_body("", 64, json::object());
  ASSERT_TRUE(std::holds_alternative<json>(empty));
  EXPECT_EQ(std::get<json>(empty), json::object());
}

TEST(Auth, BearerMatchesOnlyTheExactToken) {
  EXPECT_TRUE(bearer_matches("Bearer abc123", "abc123"));
  EXPECT_TRUE(bearer_matches("bearer abc123", "abc123"));
  EXPECT_FALSE(bearer_matches("Bearer abc1234", "abc123"));
  EXPECT_FALSE(bearer_matches("Bearer abc12", "abc123"));
  EXPECT_FALSE(bearer_matches("Basic abc123", "abc123"));
  EXPECT_FALSE(bearer_matches("Bearer ", ""));
  EXPECT_FALSE(bearer_matches("abc123", "abc123"));
}

TEST(Auth, GeneratedTokensAre32HexCharactersAndDiffer) {
  const auto a = generate_token(), b = generate_token();
  EXPECT_EQ(a.size(), 32u);
  EXPECT_EQ(a.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_NE(a, b);
}

TEST(Router, MatchesParametersAndReportsAllowedMethods) {
  Router r;
  r.add("GET", "/api/runs/{id}/events", Access::Read, [](const Request&) { return Response{}; });
  r.add("POST", "/api/plans", Access::Command, [](const Request&) { return Response{}; });
  r.add("GET", "/api/plans", Access::Read, [](const Request&) { return Response{}; });
  Request req;
  req.method = "GET";
  req.path = "/api/runs/12/events";
  auto m = r.match(req);
  ASSERT_NE(m.handler, nullptr);
  EXPECT_EQ(req.params.at("id"), "12");
  req.method = "DELETE";
  req.path = "/api/plans";
  m = r.match(req);
  EXPECT_EQ(m.handler, nullptr);
  EXPECT_EQ(m.allow, "POST, GET");
  req.path = "/api/nothing";
  EXPECT_TRUE(r.match(req).allow.empty());
}

TEST(Http, SplitTargetDecodesTheQuery) {
  std::string path;
  std::map<std::string, std::string> query;
  ASSERT_TRUE(split_target("/api/runs/3/events?after=17&limit=5&name=a%20b", path, query));
  EXPECT_EQ(path, "/api/runs/3/events");
  EXPECT_EQ(query.at("after"), "17");
  EXPECT_EQ(query.at("name"), "a b");
  EXPECT_FALSE(split_target("http://x/", path, query));
  EXPECT_FALSE(split_target("/a?x=%zz", path, query));
}

}  // namespace
}  // namespace gannet::web
