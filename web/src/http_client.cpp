#include "gannet/web/http_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <optional>

namespace gannet::web {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using boost::system::error_code;

std::string Url::str() const { return "http://" + host + ":" + port + base; }

std::optional<Url> parse_url(std::string_view text) {
  constexpr std::string_view kScheme = "http://";
  if (text.substr(0, kScheme.size()) != kScheme) return std::nullopt;
  text.remove_prefix(kScheme.size());
  const auto slash = text.find('/');
  std::string_view authority = text.substr(0, slash);
  Url url;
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

}  // namespace

struct HttpClient::Impl {
  Url url;
  std::string token;
  std::chrono::milliseconds timeout;
  net::io_context ioc;
  std::optional<beast::tcp_stream> stream;
  beast::flat_buffer buffer;

  error_code connect() {
    stream.emplace(ioc);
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
      stream->expires_after(timeout);
      stream->async_connect(endpoints, [&](error_code ec2, const tcp::endpoint&) {
        result = ec2;
        done = true;
      });
    });
    if (!run_until(ioc, [&] { return done; }, std::chrono::steady_clock::now() + timeout + std::chrono::seconds(1))) {
      resolver.cancel();
      stream->close();
      drain(ioc, [&] { return done; });
      stream.reset();
      return beast::error::timeout;
    }
    if (result) stream.reset();
    return result;
  }

  HttpResult exchange(const http::request<http::string_body>& req) {
    HttpResult out;
    bool done = false;
    http::response_parser<http::string_body> parser;
    parser.body_limit(256u << 20);
    if (req.method() == http::verb::head) parser.skip(true);  // a HEAD answer has a length, no body
    stream->expires_after(timeout);
    http::async_write(*stream, req, [&](error_code ec, std::size_t) {
      if (ec) {
        out.error = ec;
        done = true;
        return;
      }
      http::async_read(*stream, buffer, parser, [&](error_code ec2, std::size_t) {
        out.error = ec2;
        done = true;
      });
    });
    if (!run_until(ioc, [&] { return done; }, std::chrono::steady_clock::now() + timeout + std::chrono::seconds(1))) {
      stream->close();
      drain(ioc, [&] { return done; });
      out.error = beast::error::timeout;
    }
    if (out.error) {
      stream.reset();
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
    if (!res.keep_alive()) stream.reset();
    return out;
  }
};

HttpClient::HttpClient(Url url, std::string token, std::chrono::milliseconds timeout)
    : impl_(std::make_unique<Impl>()) {
  impl_->url = std::move(url);
  impl_->token = std::move(token);
  impl_->timeout = timeout;
}

HttpClient::~HttpClient() = default;

void HttpClient::disconnect() { impl_->stream.reset(); }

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
    const bool reused = I.stream.has_value();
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
  net::io_context ioc;
  std::optional<websocket::stream<beast::tcp_stream>> ws;
  beast::flat_buffer buffer;
  bool reading = false, read_done = false;
  error_code read_result;
  int code = 0;
  std::string reason;
};

WsClient::WsClient(std::chrono::milliseconds connect_timeout, std::chrono::milliseconds idle_timeout)
    : impl_(std::make_unique<Impl>()) {
  impl_->connect_timeout = connect_timeout;
  impl_->idle_timeout = idle_timeout;
}

WsClient::~WsClient() {
  if (impl_->ws) {
    error_code ec;
    beast::get_lowest_layer(*impl_->ws).socket().close(ec);
    impl_->ioc.restart();
    impl_->ioc.poll();
  }
}

error_code WsClient::connect(const Url& url, std::string_view target, const std::string& token) {
  auto& I = *impl_;
  I.ws.emplace(I.ioc);
  I.buffer.clear();
  I.reading = I.read_done = false;
  I.code = 0;
  I.reason.clear();
  tcp::resolver resolver(I.ioc);
  error_code result;
  bool done = false;
  const std::string path = url.base + std::string(target);
  const std::string host = url.host + ":" + url.port;
  resolver.async_resolve(url.host, url.port, [&](error_code ec, tcp::resolver::results_type r) {
    if (ec) {
      result = ec;
      done = true;
      return;
    }
    auto& lowest = beast::get_lowest_layer(*I.ws);
    lowest.expires_after(I.connect_timeout);
    lowest.async_connect(r, [&](error_code ec2, const tcp::endpoint&) {
      if (ec2) {
        result = ec2;
        done = true;
        return;
      }
      beast::get_lowest_layer(*I.ws).expires_never();
      error_code ignored;
      beast::get_lowest_layer(*I.ws).socket().set_option(tcp::no_delay(true), ignored);
      websocket::stream_base::timeout opt{I.connect_timeout, I.idle_timeout, true};
      I.ws->set_option(opt);
      I.ws->set_option(websocket::stream_base::decorator([token](websocket::request_type& req) {
        req.set(http::field::user_agent, "gannet");
        if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
      }));
      I.ws->read_message_max(64u << 20);
      I.ws->async_handshake(host, path, [&](error_code ec3) {
        result = ec3;
        done = true;
      });
    });
  });
  if (!run_until(I.ioc, [&] { return done; }, std::chrono::steady_clock::now() + I.connect_timeout * 2)) {
    resolver.cancel();
    error_code ignored;
    beast::get_lowest_layer(*I.ws).socket().close(ignored);
    drain(I.ioc, [&] { return done; });
    result = beast::error::timeout;
  }
  if (result) {
    error_code ignored;
    beast::get_lowest_layer(*I.ws).socket().close(ignored);
  }
  return result;
}

error_code WsClient::read_for(std::string& text, std::chrono::milliseconds timeout) {
  auto& I = *impl_;
  if (!I.ws) return net::error::not_connected;
  if (!I.reading) {
    I.reading = true;
    I.read_done = false;
    I.ws->async_read(I.buffer, [&I](error_code ec, std::size_t) {
      I.read_result = ec;
      I.read_done = true;
      I.reading = false;
      if (ec == websocket::error::closed) {
        I.code = I.ws->reason().code;
        I.reason = std::string(I.ws->reason().reason.c_str());
      }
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
  if (!I.ws) return net::error::not_connected;
  bool done = false;
  error_code result;
  I.ws->text(true);
  I.ws->async_write(net::buffer(text.data(), text.size()), [&](error_code ec, std::size_t) {
    result = ec;
    done = true;
  });
  if (!run_until(I.ioc, [&] { return done; }, std::chrono::steady_clock::now() + I.idle_timeout)) {
    error_code ignored;
    beast::get_lowest_layer(*I.ws).socket().close(ignored);
    drain(I.ioc, [&] { return done; });
    return beast::error::timeout;
  }
  return result;
}

void WsClient::close() {
  auto& I = *impl_;
  if (!I.ws || !I.ws->is_open()) return;
  bool done = false;
  I.ws->async_close(websocket::close_code::normal, [&](error_code) { done = true; });
  // The pending read (if any) completes with `closed` once the server answers.
  run_until(I.ioc, [&] { return done && !I.reading; }, std::chrono::steady_clock::now() + std::chrono::seconds(2));
  error_code ignored;
  beast::get_lowest_layer(*I.ws).socket().close(ignored);
  drain(I.ioc, [&] { return done; });
}

bool WsClient::is_open() const noexcept { return impl_->ws && impl_->ws->is_open(); }
int WsClient::close_code() const noexcept { return impl_->code; }
std::string WsClient::close_reason() const { return impl_->reason; }

}  // namespace gannet::web
