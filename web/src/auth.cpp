#include "gannet/web/auth.hpp"

#include <cstdlib>
#include <random>

namespace gannet::web {

ResolvedToken resolve_token(const std::optional<std::string>& configured) {
  if (configured && !configured->empty()) return {*configured, false};
  if (const char* env = std::getenv("GANNET_TOKEN"); env != nullptr && *env != '\0') return {env, false};
  return {generate_token(), true};
}

std::string generate_token() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::random_device rd;
  std::string out;
  out.reserve(32);
  for (int word = 0; word < 4; ++word) {
    std::uint32_t v = rd();
    for (int nibble = 0; nibble < 8; ++nibble) {
      out.push_back(kHex[v & 0xFu]);
      v >>= 4;
    }
  }
  return out;
}

bool constant_time_equal(std::string_view a, std::string_view b) noexcept {
  // Walk the expected text's length whatever `a` is, so the time tells nothing but lengths.
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const unsigned char ca = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    diff = static_cast<unsigned char>(diff | (ca ^ static_cast<unsigned char>(b[i])));
  }
  return diff == 0;
}

bool bearer_matches(std::string_view authorization, std::string_view token) noexcept {
  if (token.empty() || authorization.size() < 7) return false;
  static constexpr std::string_view kScheme = "bearer ";
  for (std::size_t i = 0; i < kScheme.size(); ++i) {
    char c = authorization[i];
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c != kScheme[i]) return false;
  }
  std::string_view given = authorization.substr(kScheme.size());
  while (!given.empty() && given.front() == ' ') given.remove_prefix(1);
  while (!given.empty() && (given.back() == ' ' || given.back() == '\t')) given.remove_suffix(1);
  return constant_time_equal(given, token);
}

}  // namespace gannet::web
