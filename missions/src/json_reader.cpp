#include "gannet/missions/json_reader.hpp"

#include <algorithm>
#include <string>

namespace gannet::missions {

namespace {

/// Byte offset of the first '[' or '{' (outside strings) that opens level `max_depth + 1`.
std::optional<std::size_t> too_deep_at(std::string_view text, std::size_t max_depth) noexcept {
  std::size_t depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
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
        if (++depth > max_depth) return i;
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default: break;
    }
  }
  return std::nullopt;
}

std::string at(TextPosition p) { return "line " + std::to_string(p.line) + ", column " + std::to_string(p.column); }

}  // namespace

TextPosition position_of(std::string_view text, std::size_t offset) noexcept {
  TextPosition p;
  const std::size_t upto = std::min(offset, text.size());
  for (std::size_t i = 0; i < upto; ++i) {
    if (text[i] == '\n') {
      ++p.line;
      p.column = 1;
    } else {
      ++p.column;
    }
  }
  return p;
}

JsonDocument read_json(std::string_view text, std::string_view source, std::size_t max_depth) {
  JsonDocument doc;
  auto fail = [&](std::string message) {
    doc.value = nullptr;
    doc.error = math::Diagnostic{"plan.json", "", std::move(message), std::string(source)};
  };
  if (const auto deep = too_deep_at(text, max_depth)) {
    doc.error_offset = *deep;
    fail("malformed JSON at " + at(position_of(text, *deep)) + ": arrays and objects nested deeper than the limit of " +
         std::to_string(max_depth));
    return doc;
  }
  try {
    doc.value = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte counts from 1 and points at the offending character.
    std::string what = e.what();
    if (auto p = what.find("syntax error "); p != std::string::npos) what = what.substr(p);
    doc.error_offset = e.byte == 0 ? 0 : e.byte - 1;
    fail("malformed JSON at " + at(position_of(text, *doc.error_offset)) + ": " + what);
  } catch (const nlohmann::json::exception& e) {
    // e.g. a number too large for a double ("1e999").
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    fail("malformed JSON: " + what);
  }
  return doc;
}

}  // namespace gannet::missions
