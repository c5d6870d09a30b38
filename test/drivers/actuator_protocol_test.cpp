#include "gannet/drivers/actuator_protocol.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace gannet::drivers::actuator {
namespace {

// A minimal reader of docs/actuators.dbc (BO_ and SG_ lines) and a generic little-endian signal
// codec written from the DBC definition, independent of the hand-written codecs under test.
struct DbcSignal {
  std::string name;
  unsigned start = 0;
  unsigned length = 0;
  bool little_endian = true;
  bool is_signed = false;
  double factor = 1.0;
  double offset = 0.0;
  double min = 0.0;
  double max = 0.0;
};
struct DbcMessage {
  std::uint32_t id = 0;
  std::string name;
  unsigned dlc = 0;
  std::vector<DbcSignal> signals;
};

std::map<std::string, DbcMessage> read_dbc() {
  std::ifstream f(std::string(GANNET_SOURCE_DIR) + "/docs/actuators.dbc");
  std::map<std::string, DbcMessage> out;
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) \w+)");
  const std::regex sg(
      R"(^ SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([-0-9.eE]+),([-0-9.eE]+)\) \[([-0-9.eE]+)\|([-0-9.eE]+)\])");
  std::string line;
  DbcMessage* current = nullptr;
  while (std::getline(f, line)) {
    std::smatch m;
    if (std::regex_search(line, m, bo)) {
      DbcMessage msg;
      msg.id = static_cast<std::uint32_t>(std::stoul(m[1]));
      msg.name = m[2];
      msg.dlc = static_cast<unsigned>(std::stoul(m[3]));
      current = &(out[msg.name] = msg);
    } else if (current && std::regex_search(line, m, sg)) {
      DbcSignal s;
      s.name = m[1];
      s.start = static_cast<unsigned>(std::stoul(m[2]));
      s.length = static_cast<unsigned>(std::stoul(m[3]));
      s.little_endian = m[4] == "1";
      s.is_signed = m[5] == "-";
      s.factor = std::stod(m[6]);
      s.offset = std::stod(m[7]);
      s.min = std::stod(m[8]);
      s.max = std::stod(m[9]);
      current->signals.push_back(s);
    }
  }
  return out;
}

std::uint64_t payload(const CanFrame& f) {
  std::uint64_t v = 0;
  for (unsigned i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(f.data[i]) << (8 * i);
  return v;
}

double dbc_decode(const DbcSignal& s, const CanFrame& f) {
  const std::uint64_t mask = s.length == 64 ? ~0ull : ((1ull << s.length) - 1);
  std::uint64_t raw = (payload(f) >> s.start) & mask;
  double v = static_cast<double>(raw);
  if (s.is_signed && (raw >> (s.length - 1)) & 1) v -= std::ldexp(1.0, static_cast<int>(s.length));
  return v * s.factor + s.offset;
}

void dbc_encode_raw(const DbcSignal& s, std::int64_t raw, CanFrame& f) {
  const std::uint64_t mask = (1ull << s.length) - 1;
  std::uint64_t v = payload(f);
  v &= ~(mask << s.start);
  v |= (static_cast<std::uint64_t>(raw) & mask) << s.start;
  for (unsigned i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::uint64_t covered_bits(const DbcMessage& m) {
  std::uint64_t b = 0;
  for (const auto& s : m.signals) b |= ((1ull << s.length) - 1) << s.start;
  return b;
}

const DbcSignal& sig(const DbcMessage& m, const std::string& name) {
  for (const auto& s : m.signals)
    if (s.name == name) return s;
  throw std::runtime_error("no signal " + name + " in " + m.name);
}

class ActuatorDbc : public ::testing::Test {
 protected:
  std::map<std::string, DbcMessage> dbc = read_dbc();
  std::mt19937_64 rng{17};
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
};

TEST_F(ActuatorDbc, DefinesEveryMessageWithTheIdsAndLengthsTheCodecsUse) {
  ASSERT_EQ(dbc.size(), 8u);
  EXPECT_EQ(dbc["EmergencyStop"].id, kEmergencyStopId);
  EXPECT_EQ(dbc["ThrusterSetpoint_Port"].id, kSetpointBase + kPortNode);
  EXPECT_EQ(dbc["ThrusterSetpoint_Stbd"].id, kSetpointBase + kStbdNode);
  EXPECT_EQ(dbc["ThrusterStatus_Port"].id, kStatusBase + kPortNode);
  EXPECT_EQ(dbc["ThrusterStatus_Stbd"].id, kStatusBase + kStbdNode);
  EXPECT_EQ(dbc["Heartbeat_Port"].id, kHeartbeatBase + kPortNode);
  EXPECT_EQ(dbc["Heartbeat_Controller"].id, kHeartbeatBase + kControllerNode);
  EXPECT_EQ(encode_setpoint(kPortNode, {}).dlc, dbc["ThrusterSetpoint_Port"].dlc);
  EXPECT_EQ(encode_status(kPortNode, {}).dlc, dbc["ThrusterStatus_Port"].dlc);
  EXPECT_EQ(encode_heartbeat(kPortNode, {}).dlc, dbc["Heartbeat_Port"].dlc);
  EXPECT_EQ(encode_emergency_stop({}).dlc, dbc["EmergencyStop"].dlc);
  for (const auto& [name, m] : dbc)
    for (const auto& s : m.signals) {
      EXPECT_TRUE(s.little_endian) << s.name;
      EXPECT_LE(s.start + s.length, 8 * m.dlc) << s.name;
    }
}

TEST_F(ActuatorDbc, SetpointEncodesBitExactly) {
  for (const char* name : {"ThrusterSetpoint_Port", "ThrusterSetpoint_Stbd"}) {
    const DbcMessage& m = dbc[name];
    const std::uint8_t node = static_cast<std::uint8_t>(m.id - kSetpointBase);
    for (int i = 0; i < 2000; ++i) {
      Setpoint sp{uniform(-3276.8, 3276.7), rng() % 2 == 0, static_cast<std::uint8_t>(rng())};
      const CanFrame f = encode_setpoint(node, sp);
      EXPECT_NEAR(dbc_decode(sig(m, "Setpoint_Thrust"), f), sp.thrust_n, 0.05 + 1e-9);
      EXPECT_EQ(dbc_decode(sig(m, "Setpoint_Enable"), f), sp.enable ? 1.0 : 0.0);
      EXPECT_EQ(dbc_decode(sig(m, "Setpoint_Counter"), f), sp.counter);
      EXPECT_EQ(payload(f) & ~covered_bits(m), 0u) << "bits outside every signal must be zero";
      // And the other way: a frame built from the DBC decodes to raw × factor exactly.
      CanFrame g;
      g.id = m.id;
      g.dlc = static_cast<std::uint8_t>(m.dlc);
      const auto raw = static_cast<std::int64_t>(rng() % 65536) - 32768;
      dbc_encode_raw(sig(m, "Setpoint_Thrust"), raw, g);
      dbc_encode_raw(sig(m, "Setpoint_Enable"), 1, g);
      dbc_encode_raw(sig(m, "Setpoint_Counter"), 200, g);
      const auto d = decode_setpoint(g, node);
      ASSERT_TRUE(d);
      EXPECT_NEAR(d->thrust_n, static_cast<double>(raw) * 0.1, 1e-9);
      EXPECT_TRUE(d->enable);
      EXPECT_EQ(d->counter, 200);
    }
  }
}

TEST_F(ActuatorDbc, StatusEncodesBitExactly) {
  const DbcMessage& m = dbc["ThrusterStatus_Stbd"];
  for (int i = 0; i < 2000; ++i) {
    Status s;
    s.speed_rpm = std::round(uniform(-32768, 32767));
    s.current_a = uniform(-327.68, 327.67);
    s.temperature_c = std::round(uniform(-40, 215));
    s.faults = static_cast<std::uint8_t>(rng() & 0x1F);
    s.thrust_n = uniform(-3276.8, 3276.7);
    const CanFrame f = encode_status(kStbdNode, s);
    EXPECT_EQ(dbc_decode(sig(m, "Status_Speed"), f), s.speed_rpm);
    EXPECT_NEAR(dbc_decode(sig(m, "Status_Current"), f), s.current_a, 0.005 + 1e-9);
    EXPECT_EQ(dbc_decode(sig(m, "Status_Temperature"), f), s.temperature_c);
    EXPECT_EQ(dbc_decode(sig(m, "Status_FaultWatchdog"), f), (s.faults & kFaultWatchdog) ? 1 : 0);
    EXPECT_EQ(dbc_decode(sig(m, "Status_FaultOvercurrent"), f), (s.faults & kFaultOvercurrent) ? 1 : 0);
    EXPECT_EQ(dbc_decode(sig(m, "Status_FaultOvertemp"), f), (s.faults & kFaultOvertemp) ? 1 : 0);
    EXPECT_EQ(dbc_decode(sig(m, "Status_FaultEStop"), f), (s.faults & kFaultEStop) ? 1 : 0);
    EXPECT_EQ(dbc_decode(sig(m, "Status_Disabled"), f), (s.faults & kDisabled) ? 1 : 0);
    EXPECT_NEAR(dbc_decode(sig(m, "Status_Thrust"), f), s.thrust_n, 0.05 + 1e-9);
    EXPECT_EQ(payload(f) & ~covered_bits(m), 0u);
    const auto d = decode_status(f, kStbdNode);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->speed_rpm, s.speed_rpm);
    EXPECT_EQ(d->temperature_c, s.temperature_c);
    EXPECT_EQ(d->faults, s.faults);
    EXPECT_NEAR(d->thrust_n, dbc_decode(sig(m, "Status_Thrust"), f), 1e-9);
    EXPECT_NEAR(d->current_a, dbc_decode(sig(m, "Status_Current"), f), 1e-9);
  }
}

TEST_F(ActuatorDbc, SaturatesOutOfRangeValuesInsteadOfWrapping) {
  const DbcMessage& m = dbc["ThrusterSetpoint_Port"];
  EXPECT_NEAR(dbc_decode(sig(m, "Setpoint_Thrust"), encode_setpoint(kPortNode, {1e6, true, 0})), 3276.7, 1e-9);
  EXPECT_NEAR(dbc_decode(sig(m, "Setpoint_Thrust"), encode_setpoint(kPortNode, {-1e6, true, 0})), -3276.8, 1e-9);
  EXPECT_NEAR(dbc_decode(sig(m, "Setpoint_Thrust"), encode_setpoint(kPortNode, {NAN, true, 0})), 0.0, 1e-9);
  const DbcMessage& st = dbc["ThrusterStatus_Port"];
  Status s;
  s.temperature_c = 500;
  EXPECT_EQ(dbc_decode(sig(st, "Status_Temperature"), encode_status(kPortNode, s)), 215);
}

TEST_F(ActuatorDbc, HeartbeatAndEmergencyStopEncodeBitExactly) {
  const DbcMessage& hb = dbc["Heartbeat_Port"];
  const CanFrame f = encode_heartbeat(kPortNode, {NodeState::Stopped, 77});
  EXPECT_EQ(dbc_decode(sig(hb, "Heartbeat_State"), f), 2);
  EXPECT_EQ(dbc_decode(sig(hb, "Heartbeat_Counter"), f), 77);
  const DbcMessage& es = dbc["EmergencyStop"];
  const CanFrame e = encode_emergency_stop({true});
  EXPECT_EQ(dbc_decode(sig(es, "EStop_Magic"), e), 0xE5);
  EXPECT_EQ(dbc_decode(sig(es, "EStop_Engage"), e), 1);
  EXPECT_EQ(payload(e) & ~covered_bits(es), 0u);
}

TEST(ActuatorProtocol, DecodersRejectOtherFrames) {
  CanFrame f = encode_setpoint(kPortNode, {10, true, 1});
  EXPECT_FALSE(decode_setpoint(f, kStbdNode));  // another node's setpoint
  f.extended = true;
  EXPECT_FALSE(decode_setpoint(f, kPortNode));
  f = encode_setpoint(kPortNode, {10, true, 1});
  f.dlc = 3;
  EXPECT_FALSE(decode_setpoint(f, kPortNode));
  f = encode_setpoint(kPortNode, {10, true, 1});
  f.remote = true;
  EXPECT_FALSE(decode_setpoint(f, kPortNode));
  CanFrame e = encode_emergency_stop({true});
  e.data[0] = 0xE4;  // corrupted magic: ignored
  EXPECT_FALSE(decode_emergency_stop(e));
  CanFrame h = encode_heartbeat(kPortNode, {});
  h.data[0] = 9;
  EXPECT_FALSE(decode_heartbeat(h, kPortNode));
}

}  // namespace
}  // namespace gannet::drivers::actuator
