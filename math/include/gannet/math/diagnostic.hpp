#pragma once
// The error value returned by every validation in Gannet (STYLE.md, "Errors"): loading a
// vehicle file, configuring a task, and (later) validating a plan all return *all* their
// diagnostics at once instead of stopping at the first.

#include <string>
#include <vector>

namespace gannet::math {

/// One problem found by a validation.
/// `code` is stable (tests and tools match on it), `pointer` is the RFC 6901 JSON pointer of
/// the offending value inside `source` ("" = the whole document), `source` names the document
/// (a file path, "builtin:morvarid", a task name), and `message` is for humans.
struct Diagnostic {
  std::string code;
  std::string pointer;
  std::string message;
  std::string source;

  /// "source: pointer: message [code]", omitting empty parts.
  std::string to_string() const;
};

using Diagnostics = std::vector<Diagnostic>;

}  // namespace gannet::math
