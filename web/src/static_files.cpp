#include "gannet/web/static_files.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <iterator>
#include <sstream>
#include <utility>

namespace gannet::web {

namespace fs = std::filesystem;

StaticFiles::StaticFiles(fs::path root) : root_(std::move(root)) {}

namespace {

bool under(const fs::path& p, const fs::path& root) {
  auto [r, q] = std::mismatch(root.begin(), root.end(), p.begin(), p.end());
  return r == root.end();
}

}  // namespace

std::optional<fs::path> StaticFiles::resolve(std::string_view url_path) const {
  const auto decoded = percent_decode(url_path, false);
  if (!decoded || decoded->empty() || decoded->front() != '/') return std::nullopt;
  if (decoded->find('\\') != std::string::npos) return std::nullopt;
  // Segment check on the decoded text: "..", "." and empty segments in the middle are refused
  // outright rather than normalised, so no spelling of a parent directory gets through.
  fs::path relative;
  std::string_view rest(*decoded);
  rest.remove_prefix(1);
  while (!rest.empty()) {
    const auto slash = rest.find('/');
    const std::string_view seg = rest.substr(0, slash);
    rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash + 1);
    if (seg == "." || seg == "..") return std::nullopt;
    if (seg.empty()) {
      if (rest.empty()) break;  // trailing slash
      return std::nullopt;
    }
    relative /= std::string(seg);
  }
  std::error_code ec;
  const fs::path root = fs::canonical(root_, ec);
  if (ec) return std::nullopt;
  fs::path candidate = fs::canonical(root / relative, ec);
  if (ec || !under(candidate, root)) return std::nullopt;
  if (fs::is_directory(candidate, ec)) {
    candidate = fs::canonical(candidate / "index.html", ec);
    if (ec || !under(candidate, root)) return std::nullopt;
  }
  if (!fs::is_regular_file(candidate, ec)) return std::nullopt;
  return candidate;
}

Response StaticFiles::serve(std::string_view url_path) const {
  const auto file = resolve(url_path);
  if (!file) return error_response(404, "not_found", "no such file");
  std::ifstream in(*file, std::ios::binary);
  if (!in) return error_response(404, "not_found", "file cannot be read");
  Response r;
  r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  r.content_type = std::string(mime_type(file->filename().string()));
  // Hashed bundle names may be cached; index.html must be revalidated to pick up a new build.
  r.headers.emplace_back("Cache-Control", file->filename() == "index.html" ? "no-cache" : "max-age=3600");
  return r;
}

std::string_view mime_type(std::string_view filename) {
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 20> kTypes{{
      {".html", "text/html; charset=utf-8"},
      {".htm", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".gif", "image/gif"},
      {".ico", "image/vnd.microsoft.icon"},
      {".webp", "image/webp"},
      {".woff", "font/woff"},
      {".woff2", "font/woff2"},
      {".ttf", "font/ttf"},
      {".txt", "text/plain; charset=utf-8"},
      {".wasm", "application/wasm"},
      {".webmanifest", "application/manifest+json"},
  }};
  const auto dot = filename.rfind('.');
  if (dot == std::string_view::npos) return "application/octet-stream";
  std::string ext(filename.substr(dot));
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const auto& [e, type] : kTypes) {
    if (e == ext) return type;
  }
  return "application/octet-stream";
}

}  // namespace gannet::web
