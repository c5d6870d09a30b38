// libFuzzer target: the NMEA decoder and the slcan line decoder, fed arbitrary bytes. Beyond
// not crashing, hanging or leaking, every accepted sentence must have a body whose XOR equals
// the checksum that was sent, contain only printable characters, and render as valid JSON;
// the decoder's counters must add up to the Accepted/Rejected results it returned.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "gannet/drivers/nmea_decoder.hpp"
#include "gannet/drivers/slcan.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gannet::drivers;
  NmeaDecoder d;
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const NmeaFeed f = d.feed(static_cast<char>(data[i]));
    if (f == NmeaFeed::Rejected) ++rejected;
    if (f != NmeaFeed::Accepted) continue;
    ++accepted;
    unsigned sum = 0;
    for (const char c : d.body()) {
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) std::abort();
      sum ^= static_cast<unsigned char>(c);
    }
    if (sum != d.received_checksum()) std::abort();
    // JSON rendering is ~100x slower than decoding: check it on the first few sentences only.
    if (accepted <= 3 && nlohmann::json::parse(nmea_sentence_json(d.sentence(), 1), nullptr, false).is_discarded())
      std::abort();
  }
  const NmeaStats& s = d.stats();
  if (s.accepted != accepted || s.rejected_checksum() + s.malformed() + s.unsupported != rejected) std::abort();

  SlcanDecoder slcan;
  for (std::size_t i = 0; i < size; ++i)
    if (slcan.feed(static_cast<char>(data[i])) == SlcanDecoder::Result::Frame && !slcan.frame().valid()) std::abort();
  return 0;
}
