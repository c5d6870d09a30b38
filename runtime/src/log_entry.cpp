#include "gannet/runtime/log_entry.hpp"

#include <charconv>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <nlohmann/json.hpp>

namespace gannet::runtime {

namespace {

/// A double as nlohmann::json's dump() prints it: its own (allocation-free) shortest-digits
/// formatter, non-finite as null.
std::size_t format_double(double x, char* out, std::size_t size) noexcept {
  if (!std::isfinite(x)) return std::strlen(std::strcpy(out, "null"));
  return static_cast<std::size_t>(nlohmann::detail::to_chars(out, out + size, x) - out);
}

/// Length of the UTF-8 sequence starting at s[0] if it is well formed, else 0.
std::size_t utf8_length(std::string_view s) noexcept {
  const auto b = static_cast<unsigned char>(s[0]);
  const std::size_t n = b >= 0xC2 && b <= 0xDF ? 2 : b >= 0xE0 && b <= 0xEF ? 3 : b >= 0xF0 && b <= 0xF4 ? 4 : 0;
  if (n == 0 || s.size() < n) return 0;
  for (std::size_t i = 1; i < n; ++i)
    if ((static_cast<unsigned char>(s[i]) & 0xC0) != 0x80) return 0;
  return n;
}

}  // namespace

DetailWriter::DetailWriter(char* buf, std::size_t size) noexcept : buf_(buf), cap_(size - 1) {
  open('{');
  value_done();
}

bool DetailWriter::put(std::string_view text) noexcept {
  if (cut_ || finished_) return false;
  if (n_ + text.size() + kTail > cap_) {
    cut_ = true;
    return false;
  }
  text.copy(buf_ + n_, text.size());
  n_ += text.size();
  return true;
}

bool DetailWriter::put_escaped(std::string_view s) noexcept {
  // nlohmann::json's escapes (ensure_ascii off): quote, backslash and control characters;
  // a byte that is not well-formed UTF-8 becomes U+FFFD (its error_handler_t::replace).
  while (!s.empty()) {
    const auto c = static_cast<unsigned char>(s[0]);
    std::size_t used = 1;
    bool ok = true;
    switch (c) {
      case '"': ok = put("\\\""); break;
      case '\\': ok = put("\\\\"); break;
      case '\b': ok = put("\\b"); break;
      case '\f': ok = put("\\f"); break;
      case '\n': ok = put("\\n"); break;
      case '\r': ok = put("\\r"); break;
      case '\t': ok = put("\\t"); break;
      default:
        if (c < 0x20) {
          char u[8];
          std::snprintf(u, sizeof u, "\\u%04x", c);
          ok = put(u);
        } else if (c < 0x80) {
          ok = put(s.substr(0, 1));
        } else if (const std::size_t n = utf8_length(s); n > 0) {
          ok = put(s.substr(0, n));
          used = n;
        } else {
          ok = put("\xEF\xBF\xBD");
        }
    }
    if (!ok) return false;
    s.remove_prefix(used);
  }
  return true;
}

bool DetailWriter::key(std::string_view k) noexcept {
  if (depth_ <= 0) return false;
  if (!first_[depth_ - 1] && !put(",")) return false;
  first_[depth_ - 1] = false;
  if (k.empty() && closer_[depth_ - 1] == ']') return true;
  return put("\"") && put_escaped(k) && put("\":");
}

void DetailWriter::value_done() noexcept {
  if (cut_) return;
  mark_.n = n_;
  mark_.depth = depth_;
  std::memcpy(mark_.first, first_, sizeof first_);
}

void DetailWriter::open(char c) noexcept {
  if (depth_ >= kMaxDepth || !put(std::string_view(&c, 1))) {
    cut_ = true;
    return;
  }
  closer_[depth_] = c == '{' ? '}' : ']';
  first_[depth_] = true;
  ++depth_;
}

void DetailWriter::close() noexcept {
  if (cut_ || finished_ || depth_ <= 1) return;
  buf_[n_++] = closer_[--depth_];  // the room is kept (kTail)
  value_done();
}

void DetailWriter::field(std::string_view k, std::string_view value) noexcept {
  if (key(k) && put("\"") && put_escaped(value) && put("\"")) value_done();
}

void DetailWriter::field(std::string_view k, double value) noexcept {
  char text[40];
  if (key(k) && put({text, format_double(value, text, sizeof text)})) value_done();
}

void DetailWriter::field(std::string_view k, std::int64_t value) noexcept {
  char text[24];
  if (key(k) && put({text, static_cast<std::size_t>(std::to_chars(text, text + sizeof text, value).ptr - text)})) value_done();
}

void DetailWriter::field(std::string_view k, std::uint64_t value) noexcept {
  char text[24];
  if (key(k) && put({text, static_cast<std::size_t>(std::to_chars(text, text + sizeof text, value).ptr - text)})) value_done();
}

void DetailWriter::field(std::string_view k, bool value) noexcept {
  if (key(k) && put(value ? "true" : "false")) value_done();
}

void DetailWriter::null_field(std::string_view k) noexcept {
  if (key(k) && put("null")) value_done();
}

void DetailWriter::begin_array(std::string_view k) noexcept {
  if (key(k)) open('[');
}

void DetailWriter::begin_object(std::string_view k) noexcept {
  if (key(k)) open('{');
}

void DetailWriter::end_array() noexcept { close(); }
void DetailWriter::end_object() noexcept { close(); }

std::size_t DetailWriter::finish() noexcept {
  if (finished_) return n_;
  if (cut_) {
    // Back to the last complete value; close what is open there and say so.
    n_ = mark_.n;
    depth_ = mark_.depth;
    std::memcpy(first_, mark_.first, sizeof first_);
    while (depth_ > 1) buf_[n_++] = closer_[--depth_];
    const std::string_view mark = first_[0] ? "\"truncated\":true" : ",\"truncated\":true";
    mark.copy(buf_ + n_, mark.size());
    n_ += mark.size();
  }
  while (depth_ > 0) buf_[n_++] = closer_[--depth_];
  buf_[n_] = '\0';
  finished_ = true;
  if (set_size_ != nullptr) set_size_(target_, n_, cut_);
  return n_;
}

}  // namespace gannet::runtime
