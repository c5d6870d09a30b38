#pragma once
// The onboard process as a service: a plan store, one mission at a time run by a MissionRunner
// on its own control thread, its run log in SQLite, and a live view for the vehicle API
// (docs/api.md). `gannet sim`, `gannet sim --serve` and `gannet run` all drive a vehicle
// through this class; the web server (web/) only translates HTTP to these calls.
//
// Threads: every public method is thread-safe. The control thread never waits on a reader:
// it publishes a status copy and appends events under one short mutex per cycle (ARCHITECTURE
// "observers"), and readers poll. Disk I/O happens on the LogWriter thread and on the callers'
// threads (plan upload, history queries), never on the control thread.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/missions/checker.hpp"
#include "gannet/runtime/mission_runner.hpp"
#include "gannet/runtime/vehicle_io.hpp"
#include "gannet/storage/records.hpp"

namespace gannet::runtime {

/// What the plan checker knows of a vehicle (missions::VehicleLimits): the model's top speed,
/// a turn of about two hull lengths (the tightest circle a differential-thrust hull flies at
/// cruise; REFERENCE.md §2.3 sizes its search ball so for the same reason), and the battery
/// with the hull's surge damping for the energy estimate. Every checking path uses this one.
missions::VehicleLimits vehicle_limits(const drivers::VehicleDefinition& v);
/// A lookup that resolves a plan's "vehicle" (built-in name or file) to vehicle_limits().
missions::VehicleLookup vehicle_lookup();
/// A lookup that answers with `v`'s limits whatever the plan names (the vehicle that flies it).
missions::VehicleLookup vehicle_lookup(const drivers::VehicleDefinition& v);


/// The sender of a command given in-process (gannet sim and gannet run's own command line,
/// tests): the run log's detail "from" of what they start, pause, resume or abort.
inline constexpr std::string_view kLocalSender = "local";

struct VehicleOptions {
  drivers::VehicleDefinition vehicle;
  /// Run log. Required: plans, runs, events and telemetry history live here, and a run left
  /// unfinished in it (kill -9, power loss) is resumed by the constructor.
  std::string db_path;
  SimOptions sim;  ///< seed, current, control rate (planned_* and scripted_events are per start)
  /// Pace: 0 runs as fast as the CPU allows; 1 is real time; X > 1 is X times real time.
  double speedup = 1.0;
  double log_telemetry_hz = 1.0;     ///< telemetry rows in the run log
  double checkpoint_period_s = 10.0; ///< mission time between checkpoints (a simulated run: replayed)
  /// Mission time between checkpoints with real drivers in the loop (SimOptions::io): such a run
  /// is restored, not replayed, so this bounds the mission progress a crash loses (plus one
  /// commit, docs/runtime.md "With real drivers in the loop: restore" has the figures).
  double driver_checkpoint_period_s = 0.5;
  /// In-memory live event history kept for readers (older ones come from the database).
  std::size_t live_events = 4096;
};

/// Paced runs: how late the loop woke for each period, and how long each cycle computed.
struct LoopTiming {
  std::uint64_t cycles = 0;
  double jitter_p50_ms = 0, jitter_p99_ms = 0, jitter_max_ms = 0;
  double compute_p50_us = 0, compute_p99_us = 0, compute_max_us = 0;
  /// Checkpoints: how many, what building one cost the control thread (the state, its JSON and
  /// the push to the writer), the last one's size, and the writer's commits (the transaction
  /// with the events, telemetry and checkpoint; off the loop), longest and how many.
  std::uint64_t checkpoints = 0;
  double checkpoint_p50_us = 0, checkpoint_max_us = 0;
  std::size_t checkpoint_bytes = 0;
  double commit_max_ms = 0;
  std::uint64_t commits = 0;
};

struct Alarm {
  double t_s = 0;
  std::string name;
  std::string message;
};

/// What GET /api/status shows: a copy published by the control thread.
struct VehicleStatus {
  std::string vehicle;
  std::string state = "idle";  ///< idle | running | paused | completed | aborted | failed
  std::optional<std::int64_t> run;
  std::string plan_id;
  std::string plan_name;
  LoopSnapshot loop;  ///< position, heading, step, progress, ETA, commands
  std::uint64_t last_seq = 0;
  std::vector<StepRecord> steps;
  std::vector<TaskHealth> tasks;
  /// The real drivers' health with its reason and counts (empty without drivers).
  std::vector<DriverHealth> drivers;
  std::vector<Alarm> alarms;
  bool simulated = true;
  /// The plan's limits.link_timeout_s is running out: no operator traffic for that long.
  bool link_lost = false;
  std::uint64_t generation = 0;  ///< bumps on every publication (readers poll for change)
};

/// Result of a command: ok, or an HTTP-like failure with a message.
struct CommandResult {
  enum class Code { Ok, NotFound, Conflict, Invalid };
  Code code = Code::Ok;
  std::string message;
  std::optional<std::int64_t> run;
  std::string state;
  [[nodiscard]] bool ok() const noexcept { return code == Code::Ok; }
};

/// A contact report from outside the loop (POST /api/contacts): a mothership's own GNSS, a
/// shore radar track. `t_s` is mission time (as telemetry's t); the position is local NED or
/// WGS-84 latitude/longitude (needs the plan's origin); course and speed over the ground (NaN:
/// unknown). Name and length are optional (empty / NaN: unchanged).
struct ContactInput {
  std::uint32_t id = 0;
  double t_s = 0;
  bool geodetic = false;
  double n_m = 0, e_m = 0;
  double lat_deg = 0, lon_deg = 0;
  double cog_deg = std::numeric_limits<double>::quiet_NaN();
  double sog_mps = std::numeric_limits<double>::quiet_NaN();
  std::string name;
  double length_m = std::numeric_limits<double>::quiet_NaN();
};

/// A plan upload's outcome.
struct UploadResult {
  std::string plan_id;  ///< content hash (set when stored)
  missions::CheckReport report;
  [[nodiscard]] bool accepted() const noexcept { return report.valid() && report.verified(); }
};

/// The compiled net of the current (or last) run and its marking.
struct NetView {
  std::int64_t run = 0;
  std::string plan_id;
  std::shared_ptr<const missions::CompiledMission> mission;
  std::vector<engine::Tokens> marking;
};

class Vehicle {
 public:
  /// Opens the run log; if it holds an unfinished run, resumes it from its last checkpoint
  /// (a `resumed` event is logged) and starts the control thread. Throws std::runtime_error
  /// (storage::StorageError) if the database cannot be opened.
  explicit Vehicle(VehicleOptions options);
  /// Stops the control thread; a running mission stays "running" in the log (so that a
  /// restart resumes it) unless stop_and_fail() was called.
  ~Vehicle();
  Vehicle(const Vehicle&) = delete;
  Vehicle& operator=(const Vehicle&) = delete;

  /// Stops the control thread now (as the destructor does): an unfinished mission is
  /// checkpointed, and last_report() then holds its report so far (outcome "stopped").
  void stop();
  [[nodiscard]] const std::string& name() const noexcept;
  [[nodiscard]] const drivers::VehicleDefinition& definition() const noexcept;

  /// Checks and verifies a plan; stores it when accepted. `source` names it in diagnostics.
  /// While a mission is running or paused, its run log notes the stored plan ("operator"
  /// "plan.stored", detail {"plan_id", "from"}) at the next cycle.
  UploadResult upload_plan(std::string_view text, std::string_view source, std::string_view from = kLocalSender);
  [[nodiscard]] std::vector<storage::PlanRecord> plans() const;
  [[nodiscard]] std::optional<storage::PlanRecord> plan(const std::string& plan_id) const;
  /// The checked plan (parsed and expanded) for geometry; nullopt if unknown.
  [[nodiscard]] std::shared_ptr<const missions::Plan> parsed_plan(const std::string& plan_id) const;

  /// Starts a stored plan as a new run. Conflict while a mission is running or paused. The
  /// run's `start` event carries detail {"from": from} (kept in the run's config, so a resumed
  /// run logs it again the same); its scripted events {"from": "script"}.
  CommandResult start(const std::string& plan_id, std::vector<std::pair<double, std::string>> scripted_events = {},
                      std::string_view from = kLocalSender);
  /// "pause" | "resume" | "abort": queued for the next cycle, and logged then as an "event" (or
  /// "ignored") entry with detail {"from": from}; recorded with its sender, so that a resumed
  /// run replays it with the same detail. Idempotent. Conflict with no mission running or
  /// paused; Invalid for another name. `from` is taken as given (the web edge sanitises it).
  CommandResult command(std::string_view name, std::string_view from = kLocalSender);

  /// Stops holding station after a mission's end: the thrusters are set to zero on purpose
  /// and the release is logged in the run's log ("operator" "release", detail {"from": from}).
  /// Conflict when the vehicle is not holding.
  CommandResult release(std::string_view from = kLocalSender);
  /// Operator or shore traffic: the link is alive (POST /api/heartbeat; every command counts
  /// too). A plan with limits.link_timeout_s applies its on_link_lost after that long of
  /// mission time without any, and lifts a hold when traffic returns.
  void heartbeat();
  /// Hands a contact report to the running mission's contact task (read at its next cycle;
  /// counts as link traffic). The loop records it with that cycle in the run's checkpoints, so
  /// that a resumed run replays it where it was read (not logged as an event of its own: the
  /// log's contact.new / contacts notes show the tracks). Conflict with no mission running or holding, or with 64 reports
  /// already waiting; Invalid for lat/lon when the plan has no origin.
  CommandResult report_contact(const ContactInput& contact);
  /// The latest published status (a copy; cheap).
  [[nodiscard]] VehicleStatus status() const;
  /// Live events of run `run` with seq > after_seq, from memory if still there, else from the
  /// database. `limit` caps the count.
  [[nodiscard]] std::vector<storage::EventRecord> events_after(std::int64_t run, std::uint64_t after_seq,
                                                               std::size_t limit) const;
  [[nodiscard]] std::vector<storage::TelemetryRecord> telemetry(std::int64_t run, double from_s, double to_s,
                                                                std::size_t limit) const;
  [[nodiscard]] std::vector<storage::RunRecord> runs() const;
  [[nodiscard]] std::optional<NetView> net() const;

  /// Blocks until the current mission has ended (or `timeout_s` of wall time passed; <0 waits
  /// forever). Returns its report, or nullopt when none ran / timed out.
  std::optional<RunReport> wait(double timeout_s = -1);
  /// The report of the last ended run (or, after stop(), of the unfinished one so far).
  [[nodiscard]] std::optional<RunReport> last_report() const;
  /// Loop timing of the last ended run, when it was paced (speedup > 0).
  [[nodiscard]] std::optional<LoopTiming> loop_timing() const;
  [[nodiscard]] std::vector<math::Vec2> true_track() const;
  [[nodiscard]] std::vector<math::Vec2> est_track() const;
  /// The last run's thrust, cross-track and heading, one sample a second (MissionRunner::trace).
  [[nodiscard]] std::vector<TraceSample> trace() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gannet::runtime
