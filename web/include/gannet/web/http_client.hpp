#pragma once
// Blocking HTTP and WebSocket clients over Beast, with timeouts: what the shore station's
// vehicle links use (and the tests). Each client owns its io_context and is used from one
// thread at a time.

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <boost/system/error_code.hpp>

namespace gannet::web {

/// `http[s]://HOST:PORT[/base]` split up.
struct Url {
  std::string host;
  std::string port = "80";
  std::string base;  ///< path prefix without a trailing slash ("" for none)
  bool tls = false;  ///< https:// (then `port` defaults to 443)
  [[nodiscard]] std::string str() const;
};
/// nullopt unless `text` is http[s]://host[:port][/path].
[[nodiscard]] std::optional<Url> parse_url(std::string_view text);

/// How a client verifies a TLS server (used only for https:// URLs). The server's certificate
/// must chain to `ca_file` (PEM; empty: the system's CAs) and name the URL's host (DNS name,
/// or IP address in its subjectAltName). There is no way to turn verification off.
struct ClientTls {
  std::string ca_file;
};
/// Empty when `ca_file` loads as a PEM CA certificate, else why not (naming the file).
[[nodiscard]] std::string tls_ca_error(const std::string& ca_file);

struct HttpResult {
  boost::system::error_code error;  ///< transport failure (then status is 0)
  unsigned status = 0;
  std::string body;
  std::string content_type;
  std::map<std::string, std::string> headers;  ///< lower-case names
  [[nodiscard]] bool ok() const noexcept { return !error && status >= 200 && status < 300; }
};

/// HTTP/1.1 client on one kept-alive connection (reopened when the server closed it).
class HttpClient {
 public:
  /// `token` (if not empty) is sent as `Authorization: Bearer` on every request. `timeout`
  /// bounds connecting (with the TLS handshake) and each request/response exchange. A server
  /// that fails TLS verification gives a transport error (ssl category: "certificate verify
  /// failed") and nothing, the token included, is sent to it.
  HttpClient(Url url, std::string token = {}, std::chrono::milliseconds timeout = std::chrono::seconds(5),
             ClientTls tls = {});
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  /// `target` is appended to the URL's base path. Never throws.
  HttpResult request(std::string_view method, std::string_view target, std::string body = {},
                     const std::map<std::string, std::string>& headers = {});
  HttpResult get(std::string_view target) { return request("GET", target); }
  HttpResult post(std::string_view target, std::string body) { return request("POST", target, std::move(body)); }
  /// Drops the connection (the next request reconnects).
  void disconnect();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// WebSocket client (text messages).
class WsClient {
 public:
  /// `idle_timeout`: a read fails with a timeout when nothing (not even a pong to the client's
  /// keep-alive pings, sent at half of it) arrived for this long.
  /// `tls` verifies wss:// servers (an https:// Url), as HttpClient does.
  explicit WsClient(std::chrono::milliseconds connect_timeout = std::chrono::seconds(5),
                    std::chrono::milliseconds idle_timeout = std::chrono::seconds(10), ClientTls tls = {});
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  /// Connects and upgrades `target` (appended to the URL's base path).
  boost::system::error_code connect(const Url& url, std::string_view target, const std::string& token = {});
  /// Blocks for the next text message.
  boost::system::error_code read(std::string& text);
  /// Waits at most `timeout` for the next message; a timeout leaves the connection usable.
  /// Returns would_block on timeout.
  boost::system::error_code read_for(std::string& text, std::chrono::milliseconds timeout);
  boost::system::error_code write(std::string_view text);
  /// Sends a close frame and waits briefly for the server's.
  void close();
  [[nodiscard]] bool is_open() const noexcept;
  /// After a read failed with websocket::error::closed: the server's close code and reason.
  [[nodiscard]] int close_code() const noexcept;
  [[nodiscard]] std::string close_reason() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gannet::web
