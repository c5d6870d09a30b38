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

inline constexpr std::size_t kDefaultJsonDepth = 64;

/// The deepest nesting of arrays and objects in `text` (strings skipped, escapes honoured),
/// scanning without recursion. Stops counting once past `stop_above` (returns stop_above + 1).
[[nodiscard]] std::size_t json_depth(std::string_view text, std::size_t stop_above);

/// Parses `text` as JSON; on failure the 400 `bad_json` response (syntax error with its byte
/// position, or "nested deeper than N"). An empty body parses as `empty_as` when that is not
/// discarded (commands accept no body).
[[nodiscard]] std::variant<nlohmann::json, Response> parse_json_body(
    std::string_view text, std::size_t max_depth,
    const nlohmann::json& empty_as = nlohmann::json(nlohmann::json::value_t::discarded));

}  // namespace gannet::web
