#include "gannet/web/http_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include <openssl/ssl.h>

#include <memory>
#include <optional>

namespace gannet::web {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
namespace ssl = net::ssl;
using boost::system::error_code;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

std::string Url::str() const { return (tls ? "https://" : "http://") + host + ":" + port + base; }

std::optional<Url> parse_url(std::string_view text) {
  Url url;
  if (text.substr(0, 7) == "http://") {
    text.remove_prefix(7);
  } else if (text.substr(0, 8) == "https://") {
    text.remove_prefix(8);
    url.tls = true;
    url.port = "443";
  } else {
    return std::nullopt;
  }
  const auto slash = text.find('/');
  std::string_view authority = text.substr(0, slash);
  if (slash != std::string_view::npos) {
    url.base = std::string(text.substr(slash));
    while (!url.base.empty() && url.base.back() == '/') url.base.pop_back();
  }
  const auto colon = authority.rfind(':');
  if (colon != std::string_view::npos) {
    url.port = std::string(authority.substr(colon + 1));
    authority = authority.substr(0, colon);
    if (url.port.empty() || url.port.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  }
  if (authority.empty()) return std::nullopt;
  url.host = std::string(authority);
  return url;
}

namespace {

// Runs the context until `done()` or the deadline; false on timeout.
template <class Pred>
bool run_until(net::io_context& ioc, Pred done, std::chrono::steady_clock::time_point deadline) {
  ioc.restart();
  while (!done()) {
    // 0: the deadline passed, or nothing is pending that could ever finish the operation.
    if (ioc.run_one_until(deadline) == 0) return done();
  }
  return true;
}

// After a deadline passed with an operation still pending: its handler refers to the caller's
// locals, so it must run (cancelled) before the caller returns.
template <class Pred>
void drain(net::io_context& ioc, Pred done) {
  ioc.restart();
  while (!done()) {
    if (ioc.run_one_for(std::chrono::seconds(5)) == 0) break;
  }
}

// A client context: TLS 1.2 or later, the peer verified against `ca_file` (else the system's CAs).
std::shared_ptr<ssl::context> client_context(const ClientTls& tls, error_code& ec) {
  auto ctx = std::make_shared<ssl::context>(ssl::context::tls_client);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                   ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1);
  ctx->set_verify_mode(ssl::verify_peer, ec);
  if (!ec) {
    if (tls.ca_file.empty()) ctx->set_default_verify_paths(ec);
    else ctx->load_verify_file(tls.ca_file, ec);
  }
  return ctx;
}

// Before the handshake: SNI for a host name, and the certificate must name the host (an IP
// address is checked against the certificate's IP subjectAltNames).
void prepare_tls(TlsStream& stream, const std::string& host) {
  error_code not_an_address;
  (void)net::ip::make_address(host, not_an_address);
  if (not_an_address) SSL_set_tlsext_host_name(stream.native_handle(), host.c_str());
  stream.set_verify_callback(ssl::host_name_verification(host));
}

}  // namespace

std::string tls_ca_error(const std::string& ca_file) {
  if (ca_file.empty()) return "no CA file given";
  error_code ec;
  ssl::context ctx(ssl::context::tls_client);
  ctx.load_verify_file(ca_file, ec);
  if (ec) return "cannot load the CA certificate " + ca_file + ": " + ec.message();
  return {};
}

struct HttpClient::Impl {
  Url url;
  std::string token;
  std::chrono::milliseconds timeout;
  ClientTls tls_options;
  std::shared_ptr<ssl::context> tls;  // only for https
  error_code tls_error;               // the context could not be set up (bad CA file)
  net::io_context ioc;
  std::optional<beast::tcp_stream> plain;
  std::optional<TlsStream> secure;
  beast::flat_buffer buffer;

  [[nodiscard]] bool connected() const { return plain.has_value() || secure.has_value(); }
  beast::tcp_stream& lowest() { return secure ? beast::get_lowest_layer(*secure) : *plain; }
  void reset() {
    plain.reset();
    secure.reset();
  }
  template <class F>
  void with_stream(F&& f) {
    if (secure) f(*secure);
    else f(*plain);
  }

  error_code connect() {
    if (url.tls) {
      if (!tls) tls = client_context(tls_options, tls_error);
      if (tls_error) return tls_error;
      secure.emplace(ioc, *tls);
      prepare_tls(*secure, url.host);
    } else {
      plain.emplace(ioc);
    }
    tcp::resolver resolver(ioc);
    error_code result;
    bool done = false;
    tcp::resolver::results_type endpoints;
    resolver.async_resolve(url.host, url.port, [&](error_code ec, tcp::resolver::results_type r) {
      if (ec) {
        result = ec;
        done = true;
        return;
      }
      endpoints = r;
      lowest().expires_after(timeout);
      lowest().async_connect(endpoints, [&](error_code ec2, const tcp::endpoint&) {
        if (ec2 || !secure) {
          result = ec2;
          done = true;
          return;
        }
        // Nothing is written before the server's certificate is verified.
        secure->async_handshake(ssl::stream_base::client, [&](error_code ec3) {
          result = ec3;
          done = true;
        });
      });
    });
    if (!run_until(ioc, [&] { return done; }, std::chrono::steady_clock::now() + timeout + std::chrono::seconds(1))) {
      resolver.cancel();
      lowest().close();
      drain(ioc, [&] { return done; });
      reset();
      return beast::error::timeout;
    }
    if (result) reset();
    return result;
  }

  HttpResult exchange(const http::request<http::string_body>& req) {
    HttpResult out;
    bool done = false;
    http::response_parser<http::string_body> parser;
    parser.body_limit(256u << 20);
    if (req.method() == http::verb::head) parser.skip(true);  // a HEAD answer has a length, no body
    lowest().expires_after(timeout);
    with_stream([&](auto& stream) {
      http::async_write(stream, req, [&](error_code ec, std::size_t) {
        if (ec) {
          out.error = ec;
          done = true;
          return;
        }
        http::async_read(stream, buffer, parser, [&](error_code ec2, std::size_t) {
          out.error = ec2;
          done = true;
        });
      });
    });
    if (!run_until(ioc, [&] { return done; }, std::chrono::steady_clock::now() + timeout + std::chrono::seconds(1))) {
      lowest().close();
      drain(ioc, [&] { return done; });
      out.error = beast::error::timeout;
    }
    if (out.error) {
      reset();
      return out;
    }
    auto res = parser.release();
    out.status = res.result_int();
    out.body = std::move(res.body());
    for (const auto& f : res) {
      std::string name(f.name_string());
      for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      out.headers[name] = std::string(f.value());
    }
    if (auto it = out.headers.find("content-type"); it != out.headers.end()) out.content_type = it->second;
    if (!res.keep_alive()) reset();
    return out;
  }
};

HttpClient::HttpClient(Url url, std::string token, std::chrono::milliseconds timeout, ClientTls tls)
    : impl_(std::make_unique<Impl>()) {
  impl_->url = std::move(url);
  impl_->token = std::move(token);
  impl_->timeout = timeout;
  impl_->tls_options = std::move(tls);
}

HttpClient::~HttpClient() = default;

void HttpClient::disconnect() { impl_->reset(); }

HttpResult HttpClient::request(std::string_view method, std::string_view target, std::string body,
                               const std::map<std::string, std::string>& headers) {
  auto& I = *impl_;
  http::request<http::string_body> req;
  req.method_string(method);
  req.target(I.url.base + std::string(target));
  req.version(11);
  req.set(http::field::host, I.url.host + ":" + I.url.port);
  req.set(http::field::user_agent, "gannet");
  if (!I.token.empty()) req.set(http::field::authorization, "Bearer " + I.token);
  if (!body.empty()) req.set(http::field::content_type, "application/json");
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = std::move(body);
  req.keep_alive(true);
  req.prepare_payload();
  // A kept-alive connection the server has since closed fails on first use: retry once fresh.
  for (int attempt = 0; attempt < 2; ++attempt) {
    const bool reused = I.connected();
    if (!reused) {
      if (auto ec = I.connect()) {
        HttpResult r;
        r.error = ec;
        return r;
      }
    }
    HttpResult r = I.exchange(req);
    if (!r.error || !reused) return r;
  }
  HttpResult r;
  r.error = net::error::connection_aborted;
  return r;
}

struct WsClient::Impl {
  std::chrono::milliseconds connect_timeout, idle_timeout;
  ClientTls tls_options;
  std::shared_ptr<ssl::context> tls;
  error_code tls_error;
  net::io_context ioc;
  std::optional<websocket::stream<beast::tcp_stream>> plain;
  std::optional<websocket::stream<TlsStream>> secure;
  beast::flat_buffer buffer;
  bool reading = false, read_done = false;
  error_code read_result;
  int code = 0;
  std::string reason;

  [[nodiscard]] bool connected() const { return plain.has_value() || secure.has_value(); }
  beast::tcp_stream& lowest() { return secure ? beast::get_lowest_layer(*secure) : beast::get_lowest_layer(*plain); }
  template <class F>
  decltype(auto) with_ws(F&& f) {
    if (secure) return f(*secure);
    return f(*plain);
  }
  void close_socket() {
    error_code ignored;
    lowest().socket().close(ignored);
  }
};

WsClient::WsClient(std::chrono::milliseconds connect_timeout, std::chrono::milliseconds idle_timeout, ClientTls tls)
    : impl_(std::make_unique<Impl>()) {
  impl_->connect_timeout = connect_timeout;
  impl_->idle_timeout = idle_timeout;
  impl_->tls_options = std::move(tls);
}

WsClient::~WsClient() {
  if (impl_->connected()) {
    impl_->close_socket();
    impl_->ioc.restart();
    impl_->ioc.poll();
  }
}

error_code WsClient::connect(const Url& url, std::string_view target, const std::string& token) {
  auto& I = *impl_;
  // Pending handlers of an earlier connection refer to it: run them out before replacing it.
  if (I.connected()) {
    I.close_socket();
    I.ioc.restart();
    I.ioc.poll();
  }
  I.plain.reset();
  I.secure.reset();
  if (url.tls) {
    if (!I.tls) I.tls = client_context(I.tls_options, I.tls_error);
    if (I.tls_error) return I.tls_error;
    I.secure.emplace(I.ioc, *I.tls);
    prepare_tls(I.secure->next_layer(), url.host);
  } else {
    I.plain.emplace(I.ioc);
  }
  I.buffer.clear();
  I.reading = I.read_done = false;
  I.code = 0;
  I.reason.clear();
  tcp::resolver resolver(I.ioc);
  error_code result;
  bool done = false;
  const std::string path = url.base + std::string(target);
  const std::string host = url.host + ":" + url.port;
  auto upgrade = [&] {
    I.with_ws([&](auto& ws) {
      websocket::stream_base::timeout opt{I.connect_timeout, I.idle_timeout, true};
      ws.set_option(opt);
      ws.set_option(websocket::stream_base::decorator([token](websocket::request_type& req) {
        req.set(http::field::user_agent, "gannet");
        if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
      }));
      ws.read_message_max(64u << 20);
      ws.async_handshake(host, path, [&](error_code ec3) {
        result = ec3;
        done = true;
      });
    });
  };
  resolver.async_resolve(url.host, url.port, [&](error_code ec, tcp::resolver::results_type r) {
    if (ec) {
      result = ec;
      done = true;
      return;
    }
    I.lowest().expires_after(I.connect_timeout);
    I.lowest().async_connect(r, [&](error_code ec2, const tcp::endpoint&) {
      if (ec2) {
        result = ec2;
        done = true;
        return;
      }
      error_code ignored;
      I.lowest().socket().set_option(tcp::no_delay(true), ignored);
      if (!I.secure) {
        I.lowest().expires_never();
        return upgrade();
      }
      // The token goes out in the upgrade request: only after the certificate is verified.
      I.secure->next_layer().async_handshake(ssl::stream_base::client, [&](error_code ec3) {
        I.lowest().expires_never();
        if (ec3) {
          result = ec3;
          done = true;
          return;
        }
        upgrade();
      });
    });
  });
  if (!run_until(I.ioc, [&] { return done; }, std::chrono::steady_clock::now() + I.connect_timeout * 2)) {
    resolver.cancel();
    I.close_socket();
    drain(I.ioc, [&] { return done; });
    result = beast::error::timeout;
  }
  if (result) I.close_socket();
  return result;
}

error_code WsClient::read_for(std::string& text, std::chrono::milliseconds timeout) {
  auto& I = *impl_;
  if (!I.connected()) return net::error::not_connected;
  if (!I.reading) {
    I.reading = true;
    I.read_done = false;
    I.with_ws([&I](auto& ws) {
      ws.async_read(I.buffer, [&I, &ws](error_code ec, std::size_t) {
        I.read_result = ec;
        I.read_done = true;
        I.reading = false;
        if (ec == websocket::error::closed) {
          I.code = ws.reason().code;
          I.reason = std::string(ws.reason().reason.c_str());
        }
      });
    });
  }
  if (!run_until(I.ioc, [&] { return I.read_done; }, std::chrono::steady_clock::now() + timeout))
    return net::error::would_block;
  I.read_done = false;
  if (I.read_result) return I.read_result;
  text = beast::buffers_to_string(I.buffer.data());
  I.buffer.consume(I.buffer.size());
  return {};
}

error_code WsClient::read(std::string& text) {
  while (true) {
    auto ec = read_for(text, std::chrono::hours(1));
    if (ec != net::error::would_block) return ec;
  }
}

error_code WsClient::write(std::string_view text) {
  auto& I = *impl_;
  if (!I.connected()) return net::error::not_connected;
  bool done = false;
  error_code result;
  I.with_ws([&](auto& ws) {
    ws.text(true);
    ws.async_write(net::buffer(text.data(), text.size()), [&](error_code ec, std::size_t) {
      result = ec;
      done = true;
    });
  });
  if (!run_until(I.ioc, [&] { return done; }, std::chrono::steady_clock::now() + I.idle_timeout)) {
    I.close_socket();
    drain(I.ioc, [&] { return done; });
    return beast::error::timeout;
  }
  return result;
}

void WsClient::close() {
  auto& I = *impl_;
  if (!is_open()) return;
  bool done = false;
  I.with_ws([&](auto& ws) { ws.async_close(websocket::close_code::normal, [&](error_code) { done = true; }); });
  // The pending read (if any) completes with `closed` once the server answers.
  run_until(I.ioc, [&] { return done && !I.reading; }, std::chrono::steady_clock::now() + std::chrono::seconds(2));
  I.close_socket();
  drain(I.ioc, [&] { return done; });
}

bool WsClient::is_open() const noexcept {
  return (impl_->plain && impl_->plain->is_open()) || (impl_->secure && impl_->secure->is_open());
}
int WsClient::close_code() const noexcept { return impl_->code; }
std::string WsClient::close_reason() const { return impl_->reason; }

}  // namespace gannet::web
