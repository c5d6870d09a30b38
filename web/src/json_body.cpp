#include "gannet/web/json_body.hpp"

#include "gannet/missions/json_reader.hpp"

namespace gannet::web {

static_assert(kDefaultJsonDepth == missions::kMaxJsonDepth, "one depth limit for every input path");

std::variant<nlohmann::json, Response> parse_json_body(std::string_view text, std::size_t max_depth,
                                                       const nlohmann::json& empty_as) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos && !empty_as.is_discarded()) return empty_as;
  // The one reader of external JSON (missions/json_reader.hpp): depth refused before parsing,
  // errors with line and column.
  missions::JsonDocument doc = missions::read_json(text, "body", max_depth);
  if (doc.ok()) return std::move(doc.value);
  nlohmann::json details = nlohmann::json::array();
  if (doc.error_offset) details.push_back({{"byte", *doc.error_offset}});
  return error_response(400, "bad_json", "body is " + doc.error->message, details);
}

}  // namespace gannet::web
