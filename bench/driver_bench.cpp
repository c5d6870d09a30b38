// Driver hot paths: the byte-fed NMEA decoder (sentences/s) and CAN frame encode/decode.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>
#include <vector>

#include "gannet/drivers/actuator_protocol.hpp"
#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/drivers/slcan.hpp"
#include "gannet/drivers/socketcan.hpp"

namespace {

using namespace gannet::drivers;

std::string sentence(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char cs[3];
  std::snprintf(cs, sizeof cs, "%02X", sum);
  return "$" + body + "*" + cs + "\r\n";
}

// One u-blox-like epoch plus heading and Doppler sentences: the mix a vehicle's sensors send.
const std::vector<std::string> kMix = {
    "GNRMC,083559.00,A,3844.61522,N,00909.26611,W,2.351,87.52,150623,,,A",
    "GNVTG,87.52,T,,M,2.351,N,4.354,K,A",
    "GNGGA,083559.00,3844.61522,N,00909.26611,W,1,12,0.79,12.3,M,51.9,M,,",
    "GNGSA,A,3,05,13,15,18,20,23,24,29,,,,,1.41,0.79,1.17,1",
    "GNGST,083559.00,18,2.1,1.5,78.3,1.6,2.0,3.8",
    "GNZDA,083559.00,15,06,2023,00,00",
    "HEHDT,271.1,T",
    "HEROT,-3.2,A",
    "VDVBW,3.12,-0.08,A,3.05,0.11,A",
};

std::string log_of(const std::vector<std::string>& bodies, std::size_t repeat) {
  std::string out;
  for (std::size_t r = 0; r < repeat; ++r)
    for (const auto& b : bodies) out += sentence(b);
  return out;
}

void run_decoder(benchmark::State& state, const std::vector<std::string>& bodies) {
  const std::string log = log_of(bodies, 1000);
  const auto sentences = static_cast<std::int64_t>(bodies.size() * 1000);
  NmeaDecoder d;
  std::uint64_t accepted = 0;
  for (auto _ : state) {
    for (const char c : log) accepted += d.feed(c) == NmeaFeed::Accepted;
    benchmark::DoNotOptimize(accepted);
  }
  if (accepted != static_cast<std::uint64_t>(sentences * state.iterations())) state.SkipWithError("not all accepted");
  state.SetItemsProcessed(sentences * state.iterations());
  state.SetBytesProcessed(static_cast<std::int64_t>(log.size()) * state.iterations());
}

void BM_NmeaDecodeMix(benchmark::State& s) { run_decoder(s, kMix); }
void BM_NmeaDecodeGga(benchmark::State& s) { run_decoder(s, {kMix[2]}); }
void BM_NmeaDecodeRmc(benchmark::State& s) { run_decoder(s, {kMix[0]}); }
void BM_NmeaDecodeHdt(benchmark::State& s) { run_decoder(s, {kMix[6]}); }
void BM_NmeaDecodeVbw(benchmark::State& s) { run_decoder(s, {kMix[8]}); }
BENCHMARK(BM_NmeaDecodeMix);
BENCHMARK(BM_NmeaDecodeGga);
BENCHMARK(BM_NmeaDecodeRmc);
BENCHMARK(BM_NmeaDecodeHdt);
BENCHMARK(BM_NmeaDecodeVbw);

// Checksum and framing only (every sentence rejected as unsupported before field parsing):
// the floor set by the byte loop itself.
void BM_NmeaFramingOnly(benchmark::State& s) {
  const std::string log = log_of({"GPXYZ,083559.00,A,3844.61522,N,00909.26611,W,2.351,87.52,150623,,,A"}, 1000);
  NmeaDecoder d;
  std::uint64_t rejected = 0;
  for (auto _ : s) {
    for (const char c : log) rejected += d.feed(c) == NmeaFeed::Rejected;
    benchmark::DoNotOptimize(rejected);
  }
  s.SetItemsProcessed(1000 * s.iterations());
  s.SetBytesProcessed(static_cast<std::int64_t>(log.size()) * s.iterations());
}
BENCHMARK(BM_NmeaFramingOnly);

void BM_CanEncodeSetpoint(benchmark::State& s) {
  double t = 0.0;
  for (auto _ : s) {
    t += 0.1;
    CanFrame f = actuator::encode_setpoint(actuator::kPortNode, {t, true, 3});
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_CanEncodeSetpoint);

void BM_CanDecodeStatus(benchmark::State& s) {
  actuator::Status st{1500, 12.3, 40, 0, 222.5};
  CanFrame f = actuator::encode_status(actuator::kStbdNode, st);
  for (auto _ : s) {
    benchmark::DoNotOptimize(f);
    auto d = actuator::decode_status(f, actuator::kStbdNode);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_CanDecodeStatus);

CanFrame eight_bytes() {
  CanFrame f;
  f.id = 0x18FEF100;
  f.extended = true;
  f.dlc = 8;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  return f;
}

void BM_SlcanEncode(benchmark::State& s) {
  const CanFrame f = eight_bytes();
  std::array<char, kSlcanMaxLine> buf{};
  for (auto _ : s) {
    benchmark::DoNotOptimize(f);
    auto n = slcan_encode(f, buf);
    benchmark::DoNotOptimize(n);
    benchmark::DoNotOptimize(buf);
  }
}
BENCHMARK(BM_SlcanEncode);

void BM_SlcanDecode(benchmark::State& s) {
  std::array<char, kSlcanMaxLine> buf{};
  const std::string line(buf.data(), slcan_encode(eight_bytes(), buf));
  SlcanDecoder d;
  std::uint64_t frames = 0;
  for (auto _ : s) {
    for (const char c : line) frames += d.feed(c) == SlcanDecoder::Result::Frame;
    benchmark::DoNotOptimize(frames);
  }
}
BENCHMARK(BM_SlcanDecode);

void BM_SocketCanPackUnpack(benchmark::State& s) {
  const CanFrame f = eight_bytes();
  std::array<std::uint8_t, kSocketCanFrameSize> buf{};
  CanFrame back;
  std::uint32_t cls = 0;
  CanBusState st = CanBusState::Active;
  for (auto _ : s) {
    benchmark::DoNotOptimize(f);
    socketcan_pack(f, buf);
    auto k = socketcan_unpack(buf, back, cls, st);
    benchmark::DoNotOptimize(k);
    benchmark::DoNotOptimize(back);
  }
}
BENCHMARK(BM_SocketCanPackUnpack);

}  // namespace

BENCHMARK_MAIN();
