#pragma once
// ISO/IEC 15909-2 PNML (2009 grammar) import/export of place/transition nets, and DOT export.

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

#include "gannet/engine/net.hpp"

namespace gannet::engine {

/// A malformed PNML document: where (file, 1-based line and column; 0 when unknown) and what.
class PnmlError : public std::runtime_error {
 public:
  PnmlError(std::string file, std::size_t line, std::size_t column, std::string message);
  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] std::size_t line() const noexcept { return line_; }
  [[nodiscard]] std::size_t column() const noexcept { return column_; }
  [[nodiscard]] const std::string& message() const noexcept { return message_; }

 private:
  std::string file_;
  std::size_t line_, column_;
  std::string message_;
};

/// Reads the first net of a PNML P/T document. Places, transitions and arcs may sit in nested
/// pages; reference nodes are resolved; names, graphics and other tools' `toolspecific` blocks
/// are optional and ignored. Gannet's own `toolspecific tool="gannet"` blocks carry priorities,
/// events, guards, actions and read/inhibitor arc kinds. Throws PnmlError.
[[nodiscard]] Net read_pnml_file(const std::filesystem::path& path);
/// Same, from a document in memory; `source_name` is used in error messages.
[[nodiscard]] Net read_pnml_string(std::string_view document, std::string_view source_name = "<string>");

/// Writes a net as PNML (round-trips through read_pnml_*).
void write_pnml(const Net& net, std::ostream& out);

/// Writes a net in Graphviz DOT. If `marking` is given (one entry per place), marked places
/// are highlighted and show their token count.
void write_dot(const Net& net, std::ostream& out, std::span<const Tokens> marking = {});

}  // namespace gannet::engine
