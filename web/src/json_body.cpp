#include "gannet/web/json_body.hpp"

namespace gannet::web {

std::size_t json_depth(std::string_view text, std::size_t stop_above) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    switch (c) {
      case '"': in_string = true; break;
      case '[':
      case '{':
        if (++depth > deepest) {
          deepest = depth;
          if (deepest > stop_above) return deepest;
        }
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default: break;
    }
  }
  return deepest;
}

std::variant<nlohmann::json, Response> parse_json_body(std::string_view text, std::size_t max_depth,
                                                       const nlohmann::json& empty_as) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos && !empty_as.is_discarded()) return empty_as;
  if (json_depth(text, max_depth) > max_depth) {
    return error_response(400, "bad_json", "JSON nested deeper than the limit of " + std::to_string(max_depth));
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return error_response(400, "bad_json", std::string("body is not valid JSON: ") + e.what(),
                          nlohmann::json::array({{{"byte", e.byte}}}));
  }
}

}  // namespace gannet::web
