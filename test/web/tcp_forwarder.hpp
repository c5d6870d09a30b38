#pragma once
// A TCP forwarder between the shore and a vehicle that the link-outage test can cut and
// restore: the radio link, without a radio. cut() closes every connection and stops listening
// (reconnection attempts are refused); restore() listens again on the same port. It also keeps
// every byte the clients sent (what a listener on the link would see: sent()).

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>

#include <array>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace gannet::web::test {

class TcpForwarder {
 public:
  TcpForwarder(std::string target_host, std::uint16_t target_port)
      : target_(boost::asio::ip::make_address(target_host), target_port) {
    listen(0);
    work_.emplace(ioc_.get_executor());
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~TcpForwarder() {
    run_on_io([this] { close_all(); });
    work_.reset();
    ioc_.stop();
    thread_.join();
  }
  TcpForwarder(const TcpForwarder&) = delete;
  TcpForwarder& operator=(const TcpForwarder&) = delete;

  [[nodiscard]] std::uint16_t port() const { return port_; }
  void cut() { run_on_io([this] { close_all(); }); }
  void restore() { run_on_io([this] { listen(port_); }); }
  /// Every byte clients sent through the forwarder so far, in order per connection.
  [[nodiscard]] std::string sent() const {
    std::lock_guard lock(capture_->mu);
    return capture_->bytes;
  }

 private:
  using tcp = boost::asio::ip::tcp;
  struct Capture {
    mutable std::mutex mu;
    std::string bytes;
  };
  struct Pipe : std::enable_shared_from_this<Pipe> {
    tcp::socket a, b;
    std::array<char, 16384> buf_ab{}, buf_ba{};
    std::shared_ptr<Capture> capture;
    Pipe(tcp::socket s, std::shared_ptr<Capture> c) : a(std::move(s)), b(a.get_executor()), capture(std::move(c)) {}
    void close() {
      boost::system::error_code ec;
      a.close(ec);
      b.close(ec);
    }
    void pump(tcp::socket& from, tcp::socket& to, std::array<char, 16384>& buf) {
      from.async_read_some(boost::asio::buffer(buf), [self = shared_from_this(), &from, &to, &buf](boost::system::error_code ec, std::size_t n) {
        if (ec) return self->close();
        if (&from == &self->a) {
          std::lock_guard lock(self->capture->mu);
          self->capture->bytes.append(buf.data(), n);
        }
        boost::asio::async_write(to, boost::asio::buffer(buf.data(), n), [self, &from, &to, &buf](boost::system::error_code ec2, std::size_t) {
          if (ec2) return self->close();
          self->pump(from, to, buf);
        });
      });
    }
  };

  template <class F>
  void run_on_io(F f) {
    std::promise<void> done;
    boost::asio::post(ioc_, [&] {
      f();
      done.set_value();
    });
    done.get_future().wait();
  }

  void listen(std::uint16_t port) {
    acceptor_.emplace(ioc_);
    const tcp::endpoint ep(boost::asio::ip::make_address("127.0.0.1"), port);
    acceptor_->open(ep.protocol());
    acceptor_->set_option(tcp::acceptor::reuse_address(true));
    acceptor_->bind(ep);
    acceptor_->listen();
    port_ = acceptor_->local_endpoint().port();
    accept();
  }

  void accept() {
    acceptor_->async_accept([this](boost::system::error_code ec, tcp::socket s) {
      if (ec) return;
      auto pipe = std::make_shared<Pipe>(std::move(s), capture_);
      pipes_.push_back(pipe);
      pipe->b.async_connect(target_, [pipe](boost::system::error_code ec2) {
        if (ec2) return pipe->close();
        pipe->pump(pipe->a, pipe->b, pipe->buf_ab);
        pipe->pump(pipe->b, pipe->a, pipe->buf_ba);
      });
      accept();
    });
  }

  void close_all() {
    if (acceptor_) {
      boost::system::error_code ec;
      acceptor_->close(ec);
    }
    for (auto& w : pipes_) {
      if (auto p = w.lock()) p->close();
    }
    pipes_.clear();
  }

  boost::asio::io_context ioc_;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  std::optional<tcp::acceptor> acceptor_;
  std::vector<std::weak_ptr<Pipe>> pipes_;
  tcp::endpoint target_;
  std::uint16_t port_ = 0;
  std::shared_ptr<Capture> capture_ = std::make_shared<Capture>();
  std::thread thread_;
};

}  // namespace gannet::web::test
