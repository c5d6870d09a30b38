// `gannet nmea decode FILE [--json]`: decode an NMEA 0183 log the way the vehicle's driver
// would, printing each accepted sentence and a summary of what was rejected and why.
// `gannet drivers --config VEHICLE.json [--duration S] [--json]`: list the vehicle's real
// drivers, connect to each and show live status (rates, last value, health), for bench checks.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "gannet/drivers/driver_set.hpp"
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
  summary["warnings"] = {{"bad_field", s.bad_field_warnings}};
  if (o.json) {
    summary["rejects"] = rejects;
    std::cout << Json{{"summary", summary}}.dump() << '\n';
  } else {
    std::cout << "summary: " << s.accepted << " accepted, " << s.rejected_checksum()
              << " rejected by checksum (" << s.bad_checksum << " wrong, " << s.no_checksum
              << " missing), " << s.malformed() << " malformed (" << s.bad_framing << " framing, "
              << s.bad_field << " bad field, " << s.too_few_fields << " too few fields), "
              << s.unsupported << " unsupported, " << s.garbage_bytes << " bytes outside sentences, "
              << s.bad_field_warnings << " accepted with a bad_field warning (time or date dropped)\n";
  }
  return kExitOk;
}

struct DriversOptions {
  std::string config;
  double duration_s = 60.0;
  bool json = false;
};


int run_drivers(const DriversOptions& o) {
  std::ifstream in(o.config, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "gannet drivers: cannot open %s\n", o.config.c_str());
    return kExitFailure;
  }
  std::ostringstream text;
  text << in.rdbuf();
  const auto parsed = drivers::parse_driver_config(text.str(), o.config);
  if (!parsed.config) {
    for (const auto& d : parsed.diagnostics) std::fprintf(stderr, "%s\n", d.to_string().c_str());
    return kExitUsage;
  }
  const auto start = std::chrono::steady_clock::now();
  auto opened = drivers::open_drivers(*parsed.config, [start] {
    return math::Time{std::chrono::duration_cast<math::Duration>(std::chrono::steady_clock::now() - start)};
  });
  if (!opened.drivers) {
    for (const auto& d : opened.diagnostics) std::fprintf(stderr, "%s\n", d.to_string().c_str());
    return kExitUsage;
  }
  auto& set = *opened.drivers;
  if (!o.json) {
    std::cout << "drivers from " << o.config << ":\n";
    for (const auto& d : parsed.config->drivers)
      std::cout << "  " << d.name << "  " << d.kind << "  " << d.uri << (d.simulated_nodes ? "  (simulated nodes)" : "")
                << "\n";
    std::cout << "bench mode: thruster setpoints are 0 N\n";
  }
  for (auto& a : set.actuators()) a.task->start(set.io().now());

  struct Counts {
    std::uint64_t fixes = 0, headings = 0, dopplers = 0;
  };
  std::vector<Counts> last(set.nav().size());
  const auto period = std::chrono::milliseconds(20);
  const auto end = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(o.duration_s));
  auto next_report = start + std::chrono::seconds(1);
  auto next = start;
  math::Time prev = set.io().now();
  math::Time last_report = prev;
  bool final_report = false;
  while (!final_report) {
    next += period;
    std::this_thread::sleep_until(next);  // absolute deadlines: no drift
    const math::Time now = set.io().now();
    for (auto& a : set.actuators()) {
      a.task->set_command({now, 0.0, 0.0});
      a.task->update(now, now - prev);
      tasks::TaskEvent e;
      while (a.task->poll_event(e))
        if (!o.json && !e.code.empty())
          std::cout << "  [" << a.name << "] event " << e.code << " at " << math::seconds_since_epoch(e.time) << " s\n";
    }
    set.step_simulated_nodes(now);
    // Samples would go to the filters; here they are only counted (the status does it).
    for (auto& n : set.nav()) {
      math::GpsFix g;
      math::HeadingSample h;
      math::DopplerSample d;
      while (n.source->channels().pop(g)) {
      }
      while (n.source->channels().pop(h)) {
      }
      while (n.source->channels().pop(d)) {
      }
    }
    prev = now;
    const auto wall = std::chrono::steady_clock::now();
    final_report = wall >= end;
    if (wall < next_report && !final_report) continue;
    next_report += std::chrono::seconds(1);
    Json report;
    report["t_s"] = std::round(math::seconds_since_epoch(now) * 1000.0) / 1000.0;
    report["final"] = final_report;
    Json list = Json::array();
    for (std::size_t i = 0; i < set.nav().size(); ++i) {
      const auto& n = set.nav()[i];
      const auto st = n.source->status();
      Json j;
      j["name"] = n.name;
      j["kind"] = "nav";
      j["uri"] = n.source->uri();
      j["state"] = std::string(drivers::link_state_name(st.state));
      j["fixes"] = st.gps_fixes;
      j["headings"] = st.headings;
      j["dopplers"] = st.dopplers;
      const double interval_s = std::max(1e-3, math::to_seconds(now - last_report));
      auto rate = [interval_s](std::uint64_t d) { return std::round(static_cast<double>(d) / interval_s * 10.0) / 10.0; };
      j["fix_rate_hz"] = rate(st.gps_fixes - last[i].fixes);
      j["heading_rate_hz"] = rate(st.headings - last[i].headings);
      j["doppler_rate_hz"] = rate(st.dopplers - last[i].dopplers);
      last[i] = {st.gps_fixes, st.headings, st.dopplers};
      j["accepted"] = st.accepted;
      j["rejected"] = st.rejected;
      j["warnings"] = st.warnings;
      if (st.gps_fixes > 0) {
        j["last_lat_deg"] = st.last_lat_deg;
        j["last_lon_deg"] = st.last_lon_deg;
      }
      if (st.headings > 0) j["last_heading_deg"] = st.last_heading_deg;
      j["depths"] = st.depths;
      if (st.depths > 0) {
        j["last_depth_m"] = st.last_depth_m;
        if (!std::isnan(st.last_depth_offset_m)) j["last_depth_offset_m"] = st.last_depth_offset_m;
      }
      j["reconnects"] = st.reconnects;
      j["error"] = st.last_error;
      list.push_back(j);
    }
    for (const auto& a : set.actuators()) {
      const auto bs = a.bus->status();
      Json j;
      j["name"] = a.name;
      j["kind"] = "can_actuators";
      j["uri"] = a.bus->uri();
      j["state"] = std::string(drivers::can_bus_state_name(bs.state));
      j["health"] = std::string(tasks::health_level_name(a.task->health().level));
      j["reason"] = std::string(a.task->health().reason);
      j["tx_frames"] = bs.tx_frames;
      j["rx_frames"] = bs.rx_frames;
      j["setpoints_sent"] = a.task->setpoints_sent();
      for (std::size_t k = 0; k < 2; ++k) {
        const auto& s = a.task->status(k);
        const char* side = k == 0 ? "port" : "stbd";
        if (!s) {
          j[side] = nullptr;
          continue;
        }
        j[side] = {{"thrust_n", s->thrust_n}, {"rpm", s->speed_rpm}, {"current_a", s->current_a},
                   {"temperature_c", s->temperature_c}, {"faults", s->faults},
                   {"age_s", math::to_seconds(now - a.task->status_time(k))}};
      }
      j["error"] = bs.last_error;
      list.push_back(j);
    }
    report["drivers"] = list;
    last_report = now;
    if (o.json) {
      std::cout << report.dump() << std::endl;
    } else {
      std::cout << "t=" << report["t_s"].dump() << " s\n";
      for (const auto& j : list) {
        std::cout << "  " << j["name"].get<std::string>() << ": " << j["state"].get<std::string>();
        if (j["kind"] == "nav") {
          std::cout << "  fix " << j["fix_rate_hz"] << " Hz, heading " << j["heading_rate_hz"] << " Hz, doppler "
                    << j["doppler_rate_hz"] << " Hz";
          if (j.contains("last_lat_deg")) std::cout << "  last " << j["last_lat_deg"] << ", " << j["last_lon_deg"];
          if (j.contains("last_heading_deg")) std::cout << "  hdg " << j["last_heading_deg"];
          if (j.contains("last_depth_m")) std::cout << "  depth " << j["last_depth_m"] << " m";
        } else {
          std::cout << "  health " << j["health"].get<std::string>() << " " << j["reason"].get<std::string>()
                    << "  tx " << j["tx_frames"] << " rx " << j["rx_frames"];
        }
        if (!j["error"].get<std::string>().empty()) std::cout << "  (" << j["error"].get<std::string>() << ")";
        std::cout << "\n";
      }
      std::cout.flush();
    }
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

  auto dopts = std::make_shared<DriversOptions>();
  auto* drv = app.add_subcommand("drivers", "Connect to a vehicle's real drivers and show live status (bench check)");
  drv->add_option("--config", dopts->config, "vehicle config JSON with a \"drivers\" section")->required();
  drv->add_option("--duration", dopts->duration_s, "seconds to run (default 60)")->check(CLI::Range(0.1, 86400.0));
  drv->add_flag("--json", dopts->json, "one JSON status object per second");
  drv->callback([dopts, &exit_code] { exit_code = run_drivers(*dopts); });
}

}  // namespace gannet::apps
