#pragma once
// Request bodies as JSON, with the depth limit of docs/api.md (a deeply nested body must not
// exhaust the stack of anything that walks it later).

#include <cstddef>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "gannet/web/http.hpp"

namespace gannet::web {

/// The depth limit of every external JSON document (missions::kMaxJsonDepth).
inline constexpr std::size_t kDefaultJsonDepth = 64;

/// Parses `text` with the one external-JSON reader (missions::read_json); on failure the 400
/// `bad_json` response (syntax error or "nested deeper than N", with line and column in the
/// message and the byte offset in `details`). An empty body parses as `empty_as` when that is
/// not discarded (commands accept no body).
[[nodiscard]] std::variant<nlohmann::json, Response> parse_json_body(
    std::string_view text, std::size_t max_depth,
    const nlohmann::json& empty_as = nlohmann::json(nlohmann::json::value_t::discarded));

}  // namespace gannet::web
