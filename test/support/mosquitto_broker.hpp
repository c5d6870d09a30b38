#pragma once
// A real mosquitto broker (Debian's package) for a test: its own generated config on a free
// loopback port, stopped and restarted on the same port to make an outage.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace gannet::test {

class MosquittoBroker {
 public:
  /// `extra_config` is appended to the listener's config (TLS, authentication). `dir` holds
  /// the config (and whatever files it names).
  explicit MosquittoBroker(std::filesystem::path dir, std::string extra_config = "allow_anonymous true\n")
      : dir_(std::move(dir)), extra_(std::move(extra_config)), port_(free_port()) {
    start();
  }
  ~MosquittoBroker() { stop(); }
  MosquittoBroker(const MosquittoBroker&) = delete;
  MosquittoBroker& operator=(const MosquittoBroker&) = delete;

  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  [[nodiscard]] std::string url(const std::string& scheme = "mqtt") const {
    return scheme + "://127.0.0.1:" + std::to_string(port_);
  }

  static const char* binary() {
    for (const char* p : {"/usr/sbin/mosquitto", "/usr/bin/mosquitto"})
      if (::access(p, X_OK) == 0) return p;
    return nullptr;
  }

  void start() {
    if (pid_ > 0) return;
    const auto conf = dir_ / "mosquitto.conf";
    {
      std::ofstream out(conf);
      // As root, mosquitto would drop to its own user and no longer read the test's files.
      if (::geteuid() == 0) out << "user root\n";
      out << "per_listener_settings true\nlistener " << port_ << " 127.0.0.1\n" << extra_
          << "persistence false\nlog_dest stderr\nlog_type error\n";
    }
    const char* bin = binary();
    if (bin == nullptr) throw std::runtime_error("mosquitto is not installed (scripts/install-deps.sh)");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::execl(bin, bin, "-c", conf.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Ready when it accepts connections (bounded: a broker that never comes up fails the test).
    for (int i = 0; i < 1000; ++i) {
      if (accepts()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    throw std::runtime_error("mosquitto did not come up on port " + std::to_string(port_));
  }

  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  static std::uint16_t free_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      ::close(fd);
      throw std::runtime_error("no free loopback port");
    }
    ::close(fd);
    return ntohs(a.sin_port);
  }

  [[nodiscard]] bool accepts() const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port_);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
  }

  std::filesystem::path dir_;
  std::string extra_;
  std::uint16_t port_;
  pid_t pid_ = -1;
};

}  // namespace gannet::test
