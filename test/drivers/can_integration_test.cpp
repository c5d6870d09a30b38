// Integration tests of the CAN backends against real peers: our slcan backend on a
// pseudo-terminal with the test on the other end, then with python-can's slcan driver
// (Debian python3-can) on the other end; SocketCAN live on vcan0 when it exists.
#include "gannet/drivers/can_bus.hpp"

#include <fcntl.h>
#include <net/if.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "gannet/drivers/driver_io.hpp"
#include "gannet/drivers/slcan.hpp"

namespace gannet::drivers {
namespace {

using namespace std::chrono_literals;

template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 5000ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

/// A pseudo-terminal pair; the slave is put in raw mode and held open.
struct Pty {
  int master = -1;
  int slave = -1;
  std::string slave_path;
  Pty() {
    master = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0) return;
    slave_path = ::ptsname(master);
    slave = ::open(slave_path.c_str(), O_RDWR | O_NOCTTY);
    termios t{};
    ::tcgetattr(slave, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(slave, TCSANOW, &t);
  }
  ~Pty() {
    if (slave >= 0) ::close(slave);
    if (master >= 0) ::close(master);
  }
  bool ok() const { return master >= 0 && slave >= 0; }
};

std::string read_some(int fd, std::size_t want, std::chrono::milliseconds timeout = 3000ms) {
  std::string out;
  const int flags = ::fcntl(fd, F_GETFL);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  wait_until(
      [&] {
        char buf[256];
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n > 0) out.append(buf, static_cast<std::size_t>(n));
        return out.size() >= want;
      },
      timeout);
  ::fcntl(fd, F_SETFL, flags);
  return out;
}

TEST(SlcanPty, OpensByUriSendsSetupAndExchangesFrames) {
  Pty pty;
  ASSERT_TRUE(pty.ok());
  DriverIo io;
  io.start();
  std::error_code ec;
  auto bus = open_can_bus("slcan://" + pty.slave_path + "?bitrate=250000", io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return bus->status().state == CanBusState::Active; }));
  EXPECT_EQ(read_some(pty.master, 7), "C\rS5\rO\r");

  const std::string in = "t1232AABB\rgarbage\rT1FFFFFFF0\r";
  ASSERT_EQ(::write(pty.master, in.data(), in.size()), static_cast<ssize_t>(in.size()));
  std::vector<CanFrame> got;
  ASSERT_TRUE(wait_until([&] {
    CanFrame f;
    while (bus->receive(f)) got.push_back(f);
    return got.size() >= 2;
  }));
  EXPECT_EQ(got[0].id, 0x123u);
  EXPECT_EQ(got[0].dlc, 2);
  EXPECT_EQ(got[0].data[1], 0xBB);
  EXPECT_EQ(got[1].id, 0x1FFFFFFFu);
  EXPECT_TRUE(got[1].extended);
  EXPECT_EQ(got[1].dlc, 0);
  EXPECT_EQ(bus->status().garbage, 1u);

  CanFrame out;
  out.id = 0x201;
  out.dlc = 4;
  out.data = {0x10, 0x27, 0x01, 0x05};
  ASSERT_TRUE(bus->send(out));
  EXPECT_EQ(read_some(pty.master, 14), "t201410270105\r");
  io.stop();
}

TEST(SlcanPty, ReportsDownAndRetriesWhenTheDeviceIsMissing) {
  DriverIo io;
  io.start();
  std::error_code ec;
  auto bus = open_can_bus("slcan:///dev/gannet-no-such-tty", io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return bus->status().reconnects >= 2; }));  // 250 ms, then 500 ms
  const CanBusStatus s = bus->status();
  EXPECT_EQ(s.state, CanBusState::Down);
  EXPECT_NE(s.last_error.find("/dev/gannet-no-such-tty"), std::string::npos) << s.last_error;
  CanFrame f;
  EXPECT_FALSE(bus->send(f));  // nothing is queued while down
  io.stop();
}

bool python_can_available() {
  return std::system("/usr/bin/python3 -c 'import can, serial' >/dev/null 2>&1") == 0;
}

TEST(SlcanPythonCanPeer, ExchangesFramesBothWaysThroughGarbage) {
  if (!python_can_available())
    GTEST_SKIP() << "python3-can not installed for /usr/bin/python3 (apt-get install python3-can)";
  Pty pty;
  ASSERT_TRUE(pty.ok());
  // python-can opens the slave path; our backend takes the master descriptor.
  const int master = ::dup(pty.master);
  DriverIo io;
  io.start();
  auto bus = open_slcan_fd(master, 500000, io);

  std::vector<CanFrame> ours;
  {
    CanFrame a;
    a.id = 0x201;
    a.dlc = 4;
    a.data = {0x10, 0x27, 0x01, 0x05};
    ours.push_back(a);
    CanFrame b;
    b.id = 0x18FEF100;
    b.extended = true;
    b.dlc = 8;
    b.data = {1, 2, 3, 4, 5, 6, 7, 8};
    ours.push_back(b);
    CanFrame c;
    c.id = 0x080;
    c.dlc = 0;
    ours.push_back(c);
    CanFrame d;
    d.id = 0x1FFFFFFF;
    d.extended = true;
    d.dlc = 0;
    ours.push_back(d);
  }
  const std::string cmd = "/usr/bin/python3 " GANNET_SOURCE_DIR "/test/drivers/peers/slcan_peer.py --channel " +
                          pty.slave_path + " --expect " + std::to_string(ours.size()) + " --timeout 10";
  FILE* peer = ::popen(cmd.c_str(), "r");
  ASSERT_NE(peer, nullptr);
  auto next_line = [&]() -> std::string {
    char buf[512];
    if (!std::fgets(buf, sizeof buf, peer)) return {};
    std::string s(buf);
    if (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  };
  ASSERT_EQ(next_line(), "READY");
  ASSERT_EQ(next_line(), "SENT 6");

  // python-can -> us: six frames with five garbage lines between them.
  std::vector<CanFrame> got;
  ASSERT_TRUE(wait_until([&] {
    CanFrame f;
    while (bus->receive(f)) got.push_back(f);
    return got.size() >= 6;
  }));
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(got[0].id, 0x123u);
  EXPECT_FALSE(got[0].extended);
  EXPECT_EQ(got[0].dlc, 8);
  for (std::uint8_t i = 0; i < 8; ++i) EXPECT_EQ(got[0].data[i], i + 1);
  EXPECT_EQ(got[1].id, 0x1ABCDEF0u);
  EXPECT_TRUE(got[1].extended);
  EXPECT_EQ(got[1].dlc, 0);
  EXPECT_EQ(got[2].id, 0x7FFu);
  EXPECT_EQ(got[2].dlc, 0);
  EXPECT_EQ(got[3].id, 0x1FFFFFFFu);
  EXPECT_EQ(got[3].dlc, 8);
  EXPECT_EQ(got[3].data[7], 0xFF);
  EXPECT_EQ(got[4].id, 0x000u);
  EXPECT_EQ(got[4].dlc, 1);
  EXPECT_EQ(got[5].id, 0x321u);
  EXPECT_TRUE(got[5].remote);
  EXPECT_EQ(got[5].dlc, 4);
  EXPECT_EQ(bus->status().garbage, 5u);

  // us -> python-can, which prints what it decoded and echoes each frame back.
  for (const CanFrame& f : ours) ASSERT_TRUE(bus->send(f));
  for (const CanFrame& f : ours) {
    const std::string line = next_line();
    ASSERT_EQ(line.rfind("RX ", 0), 0u) << line;
    const auto j = nlohmann::json::parse(line.substr(3));
    EXPECT_EQ(j["id"].get<std::uint32_t>(), f.id);
    EXPECT_EQ(j["extended"].get<bool>(), f.extended);
    EXPECT_EQ(j["dlc"].get<int>(), f.dlc);
    const auto data = j["data"].get<std::vector<int>>();
    ASSERT_EQ(data.size(), f.dlc);
    for (std::size_t i = 0; i < f.dlc; ++i) EXPECT_EQ(data[i], f.data[i]);
  }
  EXPECT_EQ(next_line(), "DONE 4");
  std::vector<CanFrame> echoes;
  ASSERT_TRUE(wait_until([&] {
    CanFrame f;
    while (bus->receive(f)) echoes.push_back(f);
    return echoes.size() >= ours.size();
  }));
  for (std::size_t i = 0; i < ours.size(); ++i) EXPECT_EQ(echoes[i], ours[i]);
  const int rc = ::pclose(peer);
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << rc;
  io.stop();
}

TEST(SocketCanLive, ReportsWhyItCannotOpenOnThisKernel) {
  DriverIo io;
  io.start();
  std::error_code ec;
  auto bus = open_can_bus("socketcan://gannet-none0", io, ec);
  ASSERT_FALSE(ec);
  ASSERT_TRUE(wait_until([&] { return !bus->status().last_error.empty(); }));
  const CanBusStatus s = bus->status();
  EXPECT_EQ(s.state, CanBusState::Down);
  // Without AF_CAN: "socket(PF_CAN): Address family not supported"; with it: no such interface.
  EXPECT_TRUE(s.last_error.find("socket(PF_CAN)") != std::string::npos ||
              s.last_error.find("gannet-none0") != std::string::npos)
      << s.last_error;
  io.stop();
}

TEST(SocketCanLive, ExchangesFramesOnVcan0) {
  if (::if_nametoindex("vcan0") == 0)
    GTEST_SKIP() << "no vcan0 interface (modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0); "
                    "this kernel may also lack AF_CAN";
  DriverIo io;
  io.start();
  std::error_code ec;
  auto a = open_can_bus("socketcan://vcan0", io, ec);
  auto b = open_can_bus("socketcan://vcan0", io, ec);
  ASSERT_TRUE(wait_until([&] {
    return a->status().state == CanBusState::Active && b->status().state == CanBusState::Active;
  }));
  CanFrame f;
  f.id = 0x18FEF100;
  f.extended = true;
  f.dlc = 8;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  ASSERT_TRUE(a->send(f));
  CanFrame got;
  ASSERT_TRUE(wait_until([&] { return b->receive(got); }));
  EXPECT_EQ(got, f);
  io.stop();
}

}  // namespace
}  // namespace gannet::drivers
