#pragma once
// Routes of an API: method + path pattern ("/api/runs/{id}/events") -> handler.

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/web/http.hpp"

namespace gannet::web {

/// Who may call a route: reads are open unless the server protects reads; commands always
/// need the bearer token (docs/api.md "Authentication").
enum class Access { Read, Command };

/// Handlers run on the server's worker threads (never on an I/O thread), may block on disk or
/// on the vehicle, and must not throw (a throw becomes a 500 `internal` response).
using Handler = std::function<Response(const Request&)>;

class Router {
 public:
  /// `pattern` is a path of literal segments and `{name}` parameters matching one non-empty
  /// segment (percent-decoded into Request::params). Register at start-up, before serving.
  void add(std::string method, std::string pattern, Access access, Handler handler);

  struct Match {
    const Handler* handler = nullptr;  ///< null: no route for this method and path
    Access access = Access::Read;
    /// When no handler: the methods the path accepts ("GET, POST"), empty for an unknown path.
    std::string allow;
  };
  /// Finds the route for `request` and fills request.params.
  [[nodiscard]] Match match(Request& request) const;
  [[nodiscard]] bool empty() const noexcept { return routes_.empty(); }

 private:
  struct Route {
    std::string method;
    std::vector<std::string> segments;
    Access access;
    Handler handler;
  };
  std::vector<Route> routes_;
};

/// The path split at '/', without the leading empty segment ("/a/b" -> {"a", "b"}).
[[nodiscard]] std::vector<std::string_view> split_path(std::string_view path);

}  // namespace gannet::web
