#pragma once
// Static file serving for the UI (web/ui/dist): MIME types, index.html, and no way out of the
// root directory.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "gannet/web/http.hpp"

namespace gannet::web {

/// Serves files under one root directory.
///
/// A URL path is percent-decoded once, then refused (404) if it holds a NUL, a backslash, or a
/// `.` / `..` segment, whether written plainly or encoded (`%2e%2e`). The remaining path is
/// resolved with symlinks followed and must still lie under the canonical root, so a symlink
/// pointing outside is refused too. A directory serves its index.html. Thread-safe (no state
/// but the root).
class StaticFiles {
 public:
  /// `root` need not exist yet (then every file is 404); it is canonicalised on each request.
  explicit StaticFiles(std::filesystem::path root);

  /// The file for `url_path` ("/", "/assets/app.js"), or nullopt when refused or absent.
  [[nodiscard]] std::optional<std::filesystem::path> resolve(std::string_view url_path) const;
  /// GET/HEAD of `url_path`: 200 with the file and its MIME type, or 404 `not_found`.
  [[nodiscard]] Response serve(std::string_view url_path) const;

  [[nodiscard]] const std::filesystem::path& root() const noexcept { return root_; }

 private:
  std::filesystem::path root_;
};

/// The Content-Type for a file name by its extension ("application/octet-stream" if unknown).
[[nodiscard]] std::string_view mime_type(std::string_view filename);

}  // namespace gannet::web
