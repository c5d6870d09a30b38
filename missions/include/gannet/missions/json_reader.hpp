#pragma once
// The one JSON reader for documents that come from outside (plan files on the command line,
// plans uploaded through the API, imported plans): a nesting limit shared by every input
// path, and errors that name the document, the line and the column.

#include <nlohmann/json.hpp>

#include <cstddef>
#include <optional>
#include <string_view>

#include "gannet/math/diagnostic.hpp"

namespace gannet::missions {

/// Deepest nesting of arrays and objects accepted in any external JSON document. Plans nest
/// about a dozen levels (steps, parallel branches, points); deeper input is refused before
/// it is parsed, so no reader or printer downstream ever recurses deeper than this.
inline constexpr std::size_t kMaxJsonDepth = 64;

/// A parsed JSON document, or the one diagnostic that says why it could not be read.
struct JsonDocument {
  nlohmann::json value;
  std::optional<math::Diagnostic> error;  ///< code `plan.json`, pointer "", source = the document name
  std::optional<std::size_t> error_offset; ///< byte offset (from 0) the error points at, when it has one
  [[nodiscard]] bool ok() const noexcept { return !error.has_value(); }
};

/// Reads `text` as one JSON document named `source` (a file path, "upload", ...). Refuses, with
/// the line and column of the first bracket too deep, a document nested deeper than
/// `max_depth`; reports syntax errors with line and column, and values nlohmann cannot hold
/// (1e999) by message. Never throws for any input; linear in the text.
[[nodiscard]] JsonDocument read_json(std::string_view text, std::string_view source,
                                     std::size_t max_depth = kMaxJsonDepth);

/// Line and column (both from 1) of byte `offset` in `text`.
struct TextPosition {
  std::size_t line = 1;
  std::size_t column = 1;
};
[[nodiscard]] TextPosition position_of(std::string_view text, std::size_t offset) noexcept;

}  // namespace gannet::missions
