#pragma once
// Bearer-token authentication of docs/api.md ("Authentication").

#include <optional>
#include <string>
#include <string_view>

namespace gannet::web {

/// Where the token came from (so the program prints a generated one once).
struct ResolvedToken {
  std::string token;
  bool generated = false;
};

/// The token from `configured` (e.g. --token) if non-empty, else from the environment variable
/// GANNET_TOKEN if set and non-empty, else a fresh one (generate_token()).
[[nodiscard]] ResolvedToken resolve_token(const std::optional<std::string>& configured);

/// 32 lower-case hex characters (128 bits) from std::random_device.
[[nodiscard]] std::string generate_token();

/// Compares in time that depends only on the lengths, not on where the texts differ.
[[nodiscard]] bool constant_time_equal(std::string_view a, std::string_view b) noexcept;

/// True when `authorization` is "Bearer <token>" with exactly `token` (scheme case-insensitive).
/// An empty `token` never matches.
[[nodiscard]] bool bearer_matches(std::string_view authorization, std::string_view token) noexcept;

}  // namespace gannet::web
