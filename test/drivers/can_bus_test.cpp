#include "gannet/drivers/can_bus.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>

#include <cstring>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "gannet/drivers/driver_io.hpp"
#include "gannet/drivers/slcan.hpp"
#include "gannet/drivers/socketcan.hpp"

namespace gannet::drivers {
namespace {

CanFrame frame(std::uint32_t id, bool ext, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.extended = ext;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) f.data[i++] = b;
  return f;
}

CanFrame random_frame(std::mt19937_64& rng) {
  CanFrame f;
  f.extended = rng() % 2 == 0;
  f.remote = rng() % 8 == 0;
  f.id = static_cast<std::uint32_t>(rng() & (f.extended ? 0x1FFFFFFFu : 0x7FFu));
  f.dlc = static_cast<std::uint8_t>(rng() % 9);
  if (!f.remote)
    for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(rng());
  return f;
}

// ------------------------------------------------------------------------------- loopback

TEST(LoopbackBus, DeliversToEveryOtherEndpointButNotTheSender) {
  auto a = open_loopback_bus("t1");
  auto b = open_loopback_bus("t1");
  auto c = open_loopback_bus("t1");
  auto other = open_loopback_bus("t2");
  const CanFrame f = frame(0x123, false, {1, 2, 3});
  ASSERT_TRUE(a->send(f));
  CanFrame got;
  ASSERT_TRUE(b->receive(got));
  EXPECT_EQ(got, f);
  ASSERT_TRUE(c->receive(got));
  EXPECT_EQ(got, f);
  EXPECT_FALSE(a->receive(got));
  EXPECT_FALSE(other->receive(got));
}

TEST(LoopbackBus, FiltersSelectByIdMaskAndFormat) {
  auto a = open_loopback_bus("filters");
  auto b = open_loopback_bus("filters");
  const CanFilter only_status{0x180, 0x7F0, false};
  b->set_filters(std::span(&only_status, 1));
  a->send(frame(0x181, false, {}));
  a->send(frame(0x201, false, {}));
  a->send(frame(0x181, true, {}));  // same number, extended: a different id
  CanFrame got;
  ASSERT_TRUE(b->receive(got));
  EXPECT_EQ(got.id, 0x181u);
  EXPECT_FALSE(got.extended);
  EXPECT_FALSE(b->receive(got));
  EXPECT_EQ(b->status().rx_dropped, 2u);
}

TEST(LoopbackBus, RefusesInvalidFrames) {
  auto a = open_loopback_bus("invalid");
  CanFrame f = frame(0x800, false, {});  // 12 bits in a standard id
  EXPECT_FALSE(a->send(f));
  f = frame(0x100, false, {});
  f.dlc = 9;
  EXPECT_FALSE(a->send(f));
}

TEST(LoopbackBus, SendAndReceiveAllocateNothing) {
  auto a = open_loopback_bus("alloc");
  auto b = open_loopback_bus("alloc");
  const CanFrame f = frame(0x10, false, {1});
  CanFrame got;
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    a->send(f);
    b->receive(got);
  }
  EXPECT_EQ(counter.count(), 0u);
}

TEST(LoopbackBus, FullReceiveQueueDropsAndCounts) {
  auto a = open_loopback_bus("full");
  auto b = open_loopback_bus("full");
  for (std::size_t i = 0; i < CanBus::kQueueSize + 10; ++i) a->send(frame(0x10, false, {}));
  EXPECT_EQ(b->status().rx_frames, CanBus::kQueueSize - 1);
  EXPECT_EQ(b->status().rx_dropped, 11u);
}

TEST(CanBusUri, RejectsUnknownSchemesAndBadParameters) {
  DriverIo io;
  std::error_code ec;
  EXPECT_EQ(open_can_bus("can0", io, ec), nullptr);
  EXPECT_TRUE(ec);
  EXPECT_EQ(open_can_bus("kvaser://0", io, ec), nullptr);
  EXPECT_TRUE(ec);
  EXPECT_EQ(open_can_bus("slcan:///dev/ttyACM0?bitrate=123", io, ec), nullptr);
  EXPECT_TRUE(ec);
  EXPECT_EQ(open_can_bus("slcan:///dev/ttyACM0?bitrate=fast", io, ec), nullptr);
  EXPECT_TRUE(ec);
  auto lb = open_can_bus("loopback://uri", io, ec);
  EXPECT_FALSE(ec);
  ASSERT_NE(lb, nullptr);
  EXPECT_EQ(lb->uri(), "loopback://uri");
}

// --------------------------------------------------------------------------------- slcan

std::string encode(const CanFrame& f) {
  std::array<char, kSlcanMaxLine> buf{};
  return std::string(buf.data(), slcan_encode(f, buf));
}

TEST(Slcan, EncodesStandardExtendedZeroLengthAndRemoteFrames) {
  EXPECT_EQ(encode(frame(0x123, false, {0x11, 0x22, 0x33})), "t1233112233\r");
  EXPECT_EQ(encode(frame(0x1ABCDEF0, true, {})), "T1ABCDEF00\r");
  EXPECT_EQ(encode(frame(0x7FF, false, {0, 1, 2, 3, 4, 5, 6, 0xFF})), "t7FF800010203040506FF\r");
  CanFrame r = frame(0x321, false, {});
  r.remote = true;
  r.dlc = 4;
  EXPECT_EQ(encode(r), "r3214\r");
  r.extended = true;
  EXPECT_EQ(encode(r), "R000003214\r");
}

TEST(Slcan, BitrateCodesFollowTheLawicelTable) {
  EXPECT_EQ(slcan_bitrate_code(10000), '0');
  EXPECT_EQ(slcan_bitrate_code(125000), '4');
  EXPECT_EQ(slcan_bitrate_code(500000), '6');
  EXPECT_EQ(slcan_bitrate_code(1000000), '8');
  EXPECT_FALSE(slcan_bitrate_code(83333));
}

std::vector<SlcanDecoder::Result> feed(SlcanDecoder& d, std::string_view s) {
  std::vector<SlcanDecoder::Result> out;
  for (char c : s)
    if (auto r = d.feed(c); r != SlcanDecoder::Result::Pending) out.push_back(r);
  return out;
}

TEST(Slcan, DecodesFramesWithAndWithoutAdapterTimestamp) {
  SlcanDecoder d;
  using R = SlcanDecoder::Result;
  EXPECT_EQ(feed(d, "t1233112233\r"), std::vector<R>{R::Frame});
  EXPECT_EQ(d.frame(), frame(0x123, false, {0x11, 0x22, 0x33}));
  EXPECT_FALSE(d.adapter_timestamp_ms());
  EXPECT_EQ(feed(d, "T1abcdef021122EA60\r"), std::vector<R>{R::Frame});  // lower-case hex, ts 60000
  EXPECT_EQ(d.frame(), frame(0x1ABCDEF0, true, {0x11, 0x22}));
  EXPECT_EQ(d.adapter_timestamp_ms(), 0xEA60);
}

TEST(Slcan, GarbageLinesNeverBecomeFrames) {
  SlcanDecoder d;
  using R = SlcanDecoder::Result;
  // Truncated id, length digit 9, non-hex id, data longer than the length, 12-bit standard id,
  // binary noise, an overlong line.
  EXPECT_EQ(feed(d, "t12\rT1234567892AABB\rtXYZ1AA\rt1231AABB\r"), (std::vector<R>{R::Garbage, R::Garbage, R::Garbage, R::Garbage}));
  EXPECT_EQ(feed(d, std::string("\x00\xff\xfe", 3) + "\r"), std::vector<R>{R::Garbage});
  EXPECT_EQ(feed(d, "t" + std::string(100, '1') + "\r"), std::vector<R>{R::Garbage});
  EXPECT_EQ(feed(d, "T200000000\r"), std::vector<R>{R::Garbage});  // 30-bit extended id
  EXPECT_EQ(feed(d, "garbage\r"), std::vector<R>{R::Garbage});  // not a Lawicel command letter
  // Then a good frame still decodes.
  EXPECT_EQ(feed(d, "t0010\r"), std::vector<R>{R::Frame});
}

TEST(Slcan, AcknowledgementsCommandsAndErrors) {
  SlcanDecoder d;
  using R = SlcanDecoder::Result;
  EXPECT_EQ(feed(d, "\rz\rZ\r\aS6\rO\r"), (std::vector<R>{R::Ack, R::Ack, R::Ack, R::Error, R::Command, R::Command}));
}

TEST(Slcan, RandomFramesRoundTrip) {
  std::mt19937_64 rng(5);
  SlcanDecoder d;
  for (int i = 0; i < 5000; ++i) {
    const CanFrame f = random_frame(rng);
    const auto results = feed(d, encode(f));
    ASSERT_EQ(results.size(), 1u);
    ASSERT_EQ(results[0], SlcanDecoder::Result::Frame);
    ASSERT_EQ(d.frame(), f) << encode(f);
  }
}

// ----------------------------------------------------------------------------- SocketCAN

TEST(SocketCan, PacksTheKernelFrameLayout) {
  std::array<std::uint8_t, kSocketCanFrameSize> buf{};
  socketcan_pack(frame(0x1ABCDEF0, true, {0xDE, 0xAD}), buf);
  can_frame k{};
  std::memcpy(&k, buf.data(), sizeof k);
  EXPECT_EQ(k.can_id, 0x1ABCDEF0u | CAN_EFF_FLAG);
  EXPECT_EQ(k.can_dlc, 2);
  EXPECT_EQ(k.data[0], 0xDE);
  EXPECT_EQ(k.data[1], 0xAD);
  CanFrame r = frame(0x123, false, {});
  r.remote = true;
  r.dlc = 3;
  socketcan_pack(r, buf);
  std::memcpy(&k, buf.data(), sizeof k);
  EXPECT_EQ(k.can_id, 0x123u | CAN_RTR_FLAG);
  EXPECT_EQ(k.can_dlc, 3);
}

TEST(SocketCan, RandomFramesRoundTripThroughTheKernelLayout) {
  std::mt19937_64 rng(9);
  for (int i = 0; i < 5000; ++i) {
    const CanFrame f = random_frame(rng);
    std::array<std::uint8_t, kSocketCanFrameSize> buf{};
    socketcan_pack(f, buf);
    CanFrame back;
    std::uint32_t cls = 0;
    CanBusState st = CanBusState::Active;
    ASSERT_EQ(socketcan_unpack(buf, back, cls, st), SocketCanKind::Data);
    ASSERT_EQ(back, f);
  }
}

TEST(SocketCan, ErrorFramesReportBusOffAndPassive) {
  can_frame k{};
  k.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  k.can_dlc = CAN_ERR_DLC;
  std::array<std::uint8_t, kSocketCanFrameSize> buf{};
  std::memcpy(buf.data(), &k, sizeof k);
  CanFrame f;
  std::uint32_t cls = 0;
  CanBusState st = CanBusState::Active;
  EXPECT_EQ(socketcan_unpack(buf, f, cls, st), SocketCanKind::Error);
  EXPECT_EQ(st, CanBusState::BusOff);
  EXPECT_EQ(cls, static_cast<std::uint32_t>(CAN_ERR_BUSOFF));
  k.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  k.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  std::memcpy(buf.data(), &k, sizeof k);
  EXPECT_EQ(socketcan_unpack(buf, f, cls, st), SocketCanKind::Error);
  EXPECT_EQ(st, CanBusState::ErrorPassive);
  k.data[1] = CAN_ERR_CRTL_RX_WARNING;
  std::memcpy(buf.data(), &k, sizeof k);
  socketcan_unpack(buf, f, cls, st);
  EXPECT_EQ(st, CanBusState::ErrorWarning);
}

// The kernel passes a frame when (can_id & mask) == (filter.can_id & mask), with can_id
// carrying CAN_EFF_FLAG; our filter pairs must accept exactly what CanFilter::matches accepts.
TEST(SocketCan, FilterPairsMatchLikeTheSoftwareFilters) {
  const CanFilter filters[] = {{0x180, 0x7F0, false}, {0x18FF0000, 0x1FFF0000, true}, {0x080, 0x7FF, false}};
  const auto pairs = socketcan_filters(filters);
  ASSERT_EQ(pairs.size(), 3u);
  std::mt19937_64 rng(2);
  for (int i = 0; i < 20000; ++i) {
    CanFrame f = random_frame(rng);
    if (i % 4 == 0) f.id = 0x180 + static_cast<std::uint32_t>(rng() % 16);  // make matches common
    if (i % 4 == 1) {
      f.extended = true;
      f.id = 0x18FF0000 | static_cast<std::uint32_t>(rng() & 0xFFFF);
    }
    std::array<std::uint8_t, kSocketCanFrameSize> buf{};
    socketcan_pack(f, buf);
    can_frame k{};
    std::memcpy(&k, buf.data(), sizeof k);
    bool kernel = false;
    for (const auto& p : pairs) kernel = kernel || ((k.can_id & p[1]) == (p[0] & p[1]));
    bool software = false;
    for (const auto& flt : filters) software = software || flt.matches(f);
    ASSERT_EQ(kernel, software) << std::hex << f.id << " ext " << f.extended;
  }
}

TEST(SocketCan, ErrorMaskAsksForBusOffAndControllerProblems) {
  EXPECT_TRUE(socketcan_error_mask() & CAN_ERR_BUSOFF);
  EXPECT_TRUE(socketcan_error_mask() & CAN_ERR_CRTL);
  EXPECT_TRUE(socketcan_error_mask() & CAN_ERR_RESTARTED);
}

}  // namespace
}  // namespace gannet::drivers
