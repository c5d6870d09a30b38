// `gannet nmea decode FILE [--json]`: decode an NMEA 0183 log the way the vehicle's driver
// would, printing each accepted sentence and a summary of what was rejected and why.

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "gannet/drivers/nmea_decoder.hpp"

namespace gannet::apps {
namespace {

using Json = nlohmann::ordered_json;

struct NmeaDecodeOptions {
  std::string file;
  bool json = false;
};

std::string printable(std::string_view s) {
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      out += buf;
    }
  }
  return out;
}

std::string hex2(unsigned v) {
  char buf[4];
  std::snprintf(buf, sizeof buf, "%02X", v & 0xFFu);
  return buf;
}

int run_nmea_decode(const NmeaDecodeOptions& o) {
  std::ifstream in(o.file, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "gannet nmea decode: cannot open %s\n", o.file.c_str());
    return kExitFailure;
  }
  constexpr std::size_t kMaxListedRejects = 1000;
  drivers::NmeaDecoder decoder;
  Json rejects = Json::array();
  std::uint64_t line = 1;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof buf);
    const auto n = static_cast<std::size_t>(in.gcount());
    for (std::size_t i = 0; i < n; ++i) {
      const char c = buf[i];
      const drivers::NmeaFeed f = decoder.feed(c);
      if (f == drivers::NmeaFeed::Accepted) {
        const std::string text = drivers::nmea_sentence_json(decoder.sentence(), line);
        if (o.json) {
          std::cout << text << '\n';
        } else {
          // Human form: the same fields as key=value, nulls shown as "-".
          const Json j = Json::parse(text);
          std::string out = "line " + std::to_string(line) + " " + j["talker"].get<std::string>() +
                            j["type"].get<std::string>();
          for (const auto& [key, value] : j.items()) {
            if (key == "line" || key == "type" || key == "talker") continue;
            out += " " + key + "=" +
                   (value.is_null() ? std::string("-")
                                    : value.is_string() ? value.get<std::string>() : value.dump());
          }
          std::cout << out << '\n';
        }
      } else if (f == drivers::NmeaFeed::Rejected) {
        const auto reason = decoder.last_reject();
        Json r;
        r["line"] = line;
        r["reason"] = std::string(drivers::nmea_reject_name(reason));
        r["text"] = printable(decoder.body());
        if (reason == drivers::NmeaReject::BadChecksum) {
          r["computed"] = hex2(decoder.computed_checksum());
          r["received"] = hex2(decoder.received_checksum());
        }
        if (!o.json) {
          std::cout << "line " << line << " rejected " << r["reason"].get<std::string>();
          if (r.contains("computed"))
            std::cout << " (computed " << r["computed"].get<std::string>() << ", sent "
                      << r["received"].get<std::string>() << ")";
          std::cout << ": " << r["text"].get<std::string>() << '\n';
        }
        if (rejects.size() < kMaxListedRejects) rejects.push_back(r);
      }
      if (c == '\n') ++line;
    }
  }
  const drivers::NmeaStats& s = decoder.stats();
  Json summary;
  summary["accepted"] = s.accepted;
  summary["rejected_checksum"] = s.rejected_checksum();
  summary["malformed"] = s.malformed();
  summary["unsupported"] = s.unsupported;
  summary["detail"] = {{"bad_checksum", s.bad_checksum},     {"no_checksum", s.no_checksum},
                       {"bad_framing", s.bad_framing},       {"bad_field", s.bad_field},
                       {"too_few_fields", s.too_few_fields}, {"garbage_bytes", s.garbage_bytes}};
  if (o.json) {
    summary["rejects"] = rejects;
    std::cout << Json{{"summary", summary}}.dump() << '\n';
  } else {
    std::cout << "summary: " << s.accepted << " accepted, " << s.rejected_checksum()
              << " rejected by checksum (" << s.bad_checksum << " wrong, " << s.no_checksum
              << " missing), " << s.malformed() << " malformed (" << s.bad_framing << " framing, "
              << s.bad_field << " bad field, " << s.too_few_fields << " too few fields), "
              << s.unsupported << " unsupported, " << s.garbage_bytes << " bytes outside sentences\n";
  }
  return kExitOk;
}

}  // namespace

void register_driver_commands(CLI::App& app, int& exit_code) {
  auto* nmea = app.add_subcommand("nmea", "NMEA 0183 tools");
  nmea->require_subcommand(1);
  auto opts = std::make_shared<NmeaDecodeOptions>();
  auto* decode = nmea->add_subcommand(
      "decode", "Decode an NMEA log: one line (or JSON object) per accepted sentence, then a summary");
  decode->add_option("FILE", opts->file, "NMEA log file (raw bytes as received)")->required();
  decode->add_flag("--json", opts->json, "one JSON object per accepted sentence, then {\"summary\":...}");
  decode->callback([opts, &exit_code] { exit_code = run_nmea_decode(*opts); });
}

}  // namespace gannet::apps
