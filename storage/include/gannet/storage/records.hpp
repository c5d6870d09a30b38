#pragma once
// The rows of the run log: plans, runs, events, telemetry and checkpoints.

#include <cstdint>
#include <optional>
#include <string>

namespace gannet::storage {

/// A compiled mission plan, stored once under its content hash.
struct PlanRecord {
  std::string hash;       ///< content hash of the plan (the key; put_plan is idempotent by it)
  std::string name;
  std::string plan_json;  ///< the plan as uploaded
  std::string net_pnml;   ///< the compiled net
  std::int64_t stored_wall_ms = 0;  ///< Unix time in ms when first stored
  friend bool operator==(const PlanRecord&, const PlanRecord&) = default;
};

/// One execution of a plan on a vehicle (or in simulation).
struct RunRecord {
  std::int64_t id = 0;    ///< assigned by Database::begin_run (ignored on input)
  std::string plan_hash;  ///< must name a stored plan (foreign key)
  std::string vehicle;
  std::string config_json;
  /// Stored bit-for-bit in an SQLite INTEGER: seeds >= 2^63 read back exactly through this API
  /// but show as negative numbers in raw SQL.
  std::uint64_t seed = 0;
  std::int64_t started_wall_ms = 0;
  std::optional<std::int64_t> ended_wall_ms;
  std::string outcome = "running";  ///< "running" | "completed" | "aborted" | "failed"
  friend bool operator==(const RunRecord&, const RunRecord&) = default;
};

/// One entry of a run's event log: a transition firing, a task event, an operator command,
/// a `resumed` marker, an alarm, ... `seq` numbers a run's events 1, 2, 3, ... (the shore
/// station mirrors the log by it); Database::commit_batch rejects a batch whose seqs do not
/// strictly increase past the run's last stored seq.
struct EventRecord {
  std::uint64_t seq = 0;
  double sim_time_s = 0.0;  ///< mission (loop) time; never NaN
  std::int64_t wall_ms = 0; ///< Unix time in ms
  std::string kind;         ///< "fired", "task", "operator", "resumed", "alarm", ...
  std::string name;         ///< transition or event name
  std::string step;         ///< plan step id, empty if none
  std::string detail_json;  ///< free-form JSON (stored as text, not parsed)
  friend bool operator==(const EventRecord&, const EventRecord&) = default;
};

/// One telemetry sample: true (simulator) and estimated state in the mission's local NED frame
/// (math/frames.hpp), thruster commands and cross-track error. NaN values (a diverged
/// estimate, no true state on a real vehicle) are stored as SQL NULL and read back as NaN.
struct TelemetryRecord {
  double sim_time_s = 0.0;
  double true_n_m = 0.0, true_e_m = 0.0, true_heading_rad = 0.0, true_speed_mps = 0.0;
  double est_n_m = 0.0, est_e_m = 0.0, est_heading_rad = 0.0, est_speed_mps = 0.0;
  double cmd_port_n = 0.0, cmd_stbd_n = 0.0;
  double cross_track_m = 0.0;
  std::string step;
};

/// A consistency point of a run: the runtime's state after the event with seq `last_seq`.
/// Only the latest checkpoint of a run is kept.
struct Checkpoint {
  std::uint64_t last_seq = 0;  ///< seq of the last event the state includes (0: none yet)
  double sim_time_s = 0.0;
  std::string state;  ///< opaque blob from the runtime; may contain any bytes, NULs included
  friend bool operator==(const Checkpoint&, const Checkpoint&) = default;
};

}  // namespace gannet::storage
