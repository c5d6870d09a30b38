#pragma once
// The onboard runtime: one control loop that senses, estimates, steps the mission net, guides,
// controls and actuates (ARCHITECTURE.md, "onboard loop"). The compiled mission's transitions
// start and stop the primitives' behaviours (primitives/behaviour.hpp: each built from the
// system tasks of its kind's composition); their outcomes come back as net events. After the
// mission ends the loop keeps station where it ended until released (hold()).

#include <cstdint>
#include <array>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gannet/drivers/simulated_sensors.hpp"
#include "gannet/drivers/simulated_vehicle.hpp"
#include "gannet/drivers/vehicle_definition.hpp"
#include "gannet/engine/executor.hpp"
#include "gannet/missions/compiler.hpp"
#include "gannet/tasks/battery_monitor.hpp"
#include "gannet/tasks/colregs_avoidance.hpp"
#include "gannet/tasks/complementary_navigation_task.hpp"
#include "gannet/tasks/contact_tracker.hpp"
#include "gannet/tasks/ekf_navigation_task.hpp"
#include "gannet/tasks/fading_filter_task.hpp"
#include "gannet/primitives/behaviour.hpp"
#include "gannet/runtime/log_entry.hpp"
#include "gannet/tasks/heading_controller.hpp"
#include "gannet/tasks/obstacle_avoidance.hpp"
#include "gannet/tasks/station_keeping.hpp"
#include "gannet/tasks/speed_controller.hpp"
#include "gannet/tasks/thrust_allocation.hpp"

namespace gannet::runtime {

class VehicleIo;
class SimulatedTarget;
class SimulatedContact;
class ContactTarget;

/// A system task's health and timing, for status (GET /api/status "tasks").
struct TaskHealth {
  std::string name;
  std::string state;  ///< "running" | "stopped" | "faulted" (drivers: their link state)
  double rate_hz = 0;
  double exec_us_p99 = 0;  ///< over the last measured runs
  double budget_us = 0;
  std::uint64_t overruns = 0;  ///< measured runs over budget, and deadlines missed by a period
  std::uint64_t faults = 0;    ///< Fault events raised
  std::string reason;          ///< of the last fault or degradation ("" when healthy)
};

/// Simulation set-up of a run.
struct SimOptions {
  std::uint64_t seed = 1;
  math::Vec2 current_ned_mps = math::Vec2::Zero();  ///< water current (flowing towards)
  double control_rate_hz = 50.0;
  /// Stop the simulation (outcome "failed") after this much mission time; 0: four times the
  /// plan's estimate plus ten minutes, or its max_duration_s plus ten minutes if it has one.
  double time_limit_s = 0.0;
  /// The plan's estimates (CheckReport::stats), for progress and ETA.
  double planned_length_m = 0;
  double planned_duration_s = 0;
  /// Operator events to inject at mission times (e.g. {600, "pause"}), for tests and demos.
  std::vector<std::pair<double, std::string>> scripted_events;
  /// Real drivers (vehicle_io.hpp); null: the simulated vehicle's sensors and thrusters.
  std::shared_ptr<VehicleIo> io;
  /// Measure the tasks' execution time every N-th of their runs (1: every run, for real time;
  /// the default keeps the clock reads off most cycles of a fast simulation).
  unsigned task_timing_every = 16;
  /// A running step's behaviour runs at the fastest declared period of its tasks (ILOS and
  /// station keeping 20 ms, the target tracker and the dock and intercept laws 100 ms), or at
  /// this rate when it has none (hold_heading); the heading and speed controllers and the
  /// allocation at their own declared periods.
  double guidance_rate_hz = 10.0;
  /// Watch-circle radius of station keeping while paused and after the mission's end.
  double hold_radius_m = 5.0;
  /// Mission time to keep simulating after the end, holding station (gannet sim --after):
  /// the report's hold_after_max_m is measured over it.
  double after_s = 0.0;
  /// The battery's state of charge at the start (1 = full; gannet sim --charge).
  double battery_charge = 1.0;
  /// Mission-time windows [from, to) in which the simulated GPS gives no fix (gannet sim
  /// --gps-outage), for rehearsing the navigation supervisor.
  std::vector<std::pair<double, double>> gps_outages;
  /// Who started the run (runtime::Vehicle::start's sender): the log's `start` event carries
  /// it as detail {"from": ...}; empty: detail {}.
  std::string started_by;
  /// Thruster faults to inject into the simulated plant: from mission time t, the fraction of
  /// each thruster's force delivered (port, starboard; gannet sim --thruster-fault).
  struct ThrusterFault {
    double t_s = 0, port = 1, stbd = 1;
  };
  std::vector<ThrusterFault> thruster_faults;
  /// The start gate (docs/runtime.md, "A start that waits for navigation"), as a vehicle's INS
  /// alignment: the mission's start event is posted once the navigation solution is valid, its
  /// position's 1 σ (the larger of N and E) is at most start_position_sigma_m and, for a filter
  /// that estimates the current, the current's 1 σ at most start_current_sigma_mps; until then
  /// the vehicle keeps station where it is (the hold of a pause). After start_timeout_s of
  /// waiting the mission starts anyway, with an `alarm` "nav.not_ready". The plan's timeline
  /// (scripted events, GPS outages, thruster faults, the simulated contacts, targets and moving
  /// obstacles, max_duration_s, the time limit) counts from the start; the log's times from the
  /// runner's first cycle. start_now: post the start at the first cycle, as before the gate
  /// (gannet sim --start-now).
  bool start_now = false;
  double start_position_sigma_m = 1.0;     ///< [0.01, 100] m
  double start_current_sigma_mps = 0.05;   ///< [0.001, 1] m/s
  double start_timeout_s = 120.0;          ///< [0, 86400] s
};

/// A step's state, for status and report.
enum class StepState : std::uint8_t { Pending, Running, Done, Failed, Aborted, Skipped };
/// "pending", "running", "done", "failed", "aborted", "skipped".
std::string_view step_state_name(StepState s) noexcept;
/// The inverse of step_state_name (for checkpoints); false if unknown.
bool parse_step_state(std::string_view text, StepState& out) noexcept;

/// Inputs (MissionRunner::post) that are not net events but the link supervisor's verdicts:
/// the runner applies the plan's on_link_lost. Posted like operator commands, so they are
/// recorded with their cycle and a resumed run replays them where they happened.
inline constexpr const char* kInputLinkLost = "@link.lost";
inline constexpr const char* kInputLinkRegained = "@link.regained";
/// An input that changes nothing in the net but belongs in the run log: a plan was stored on
/// the vehicle during the run (its id in RecordedInput::arg), logged as "operator" "plan.stored".
inline constexpr const char* kInputPlanStored = "@plan.stored";
/// The run was resumed here (MissionRunner::resumed; how in RecordedInput::arg): not posted but
/// applied before the cycle, so that a later replay logs its `resumed` entry again in place.
inline constexpr const char* kInputResumed = "@resumed";

/// An input the loop read from outside (MissionRunner::post), with the cycle (0-based) that
/// read it and who sent it: what a replay needs to log it again identically.
struct RecordedInput {
  std::uint64_t cycle = 0;
  std::string name;  ///< "pause" | "resume" | "abort" | kInputLinkLost | kInputLinkRegained | kInputPlanStored
  std::string from;  ///< the sender, as the log's detail "from" names it ("" for the link supervisor)
  std::string arg;   ///< kInputPlanStored: the plan id; else empty
  friend bool operator==(const RecordedInput&, const RecordedInput&) = default;
};

/// A contact report from outside the loop (MissionRunner::push_contact) with the cycle that
/// read it: a replay hands it to the tracker at the same cycle.
struct RecordedContact {
  std::uint64_t cycle = 0;
  tasks::ContactReport report;
};

/// Per-step outcome for the report.
struct StepRecord {
  std::string id;
  StepState state = StepState::Pending;
  double t_start = -1;
  double t_end = -1;
  /// Path-following steps (goto, follow_path, survey_grid): cross-track error of the true
  /// position on the step's straight legs (turns excluded); < 0 when not scored.
  double cross_track_rms_m = -1;
  double cross_track_max_m = -1;
};

/// One encounter with a vessel under COLREGs (Woerner et al. 2018's per-encounter figures).
/// Distances are from the own ship's centre to the edge of the contact's disc (half its
/// length), as min_obstacle_distance_m is to an obstacle's edge; on the simulated truth.
struct EncounterReport {
  std::string contact;    ///< its name (plan or AIS static data), else its MMSI
  std::string situation;  ///< head_on | crossing_give_way | crossing_stand_on | overtaking | overtaken
  std::optional<double> first_action_deg;  ///< signed heading change of the first action, + starboard; none: kept on
  double t_action_s = -1;          ///< mission time of that action
  double tcpa_at_action_s = 0;     ///< the tracked TCPA then
  double range_at_action_m = 0;    ///< the tracked range then
  std::optional<double> cpa_m;     ///< closest true distance over the run (simulated contacts)
  std::optional<double> t_cpa_s;   ///< mission time of it
  bool rule_ok = false;            ///< docs/runtime.md, "Contacts and COLREGs": the oracle
};

/// What `gannet sim --report` writes.
struct RunReport {
  std::string outcome;  ///< completed | aborted | failed
  double sim_time_s = 0;
  double wall_time_s = 0;
  std::vector<StepRecord> steps;
  double track_length_m = 0;
  double cross_track_rms_m = 0;  ///< over path-following steps (goto, follow_path, survey_grid)
  double cross_track_max_m = 0;
  /// The same over survey_grid steps only: the transects (turns excluded). < 0: no survey.
  double survey_cross_track_rms_m = -1;
  double nav_error_rms_m = 0;
  /// Thruster commands while cruising straight on a path-following step: on a scored straight
  /// leg, at least kCaptureTime_s after the leg began (its capture excluded), surge through the
  /// water ≥ 0.8 m/s; at the control rate. Standard deviation of T_port − T_stbd, the number of
  /// times either command changed between ahead and astern (beyond ±1 % of the rated thrust),
  /// and the RMS rate of change of the two commands. 0 when there was no such sample.
  double thrust_diff_std_n = 0;
  int thrust_reversals = 0;
  double thrust_rate_rms_nps = 0;
  std::optional<double> min_obstacle_distance_m;
  /// Closest the true track came to a simulated contact (its disc of half its length).
  std::optional<double> min_contact_distance_m;
  std::vector<EncounterReport> encounters;
  int geofence_breaches = 0;
  std::optional<bool> docked;
  std::optional<double> dock_rel_speed_mps;
  std::optional<double> miss_distance_m;
  /// Largest true distance from the end position while holding station after the end
  /// (SimOptions::after_s > 0).
  std::optional<double> hold_after_max_m;
  /// Energy drawn over the run (hotel load and thrusters, math/energy.hpp) and the state of
  /// charge at its end; unset when the vehicle file has no battery.
  std::optional<double> energy_used_wh;
  std::optional<double> battery_soc_end;
  /// The run was stopped by the simulator's time limit (a `mission.time_limit` log entry says why).
  bool time_limited = false;
  /// The log time at which the mission's start was posted: how long the start gate waited for
  /// navigation (SimOptions::start_now: 0).
  double start_wait_s = 0;
  std::uint64_t cycles = 0;
};

/// One sample a second of what the plots show (gannet sim --svg): thrust, cross-track, heading.
struct TraceSample {
  double t_s = 0;
  double cmd_port_n = 0, cmd_stbd_n = 0;
  double cross_track_m = 0;  ///< true, on a scored straight leg; NaN elsewhere
  double true_heading_rad = 0, est_heading_rad = 0;
};

/// A tracked vessel as status and telemetry show it (plan units at the edge: the API converts).
struct ContactView {
  std::uint32_t id = 0;
  tasks::ContactName name{};
  math::Vec2 pos_ned_m = math::Vec2::Zero();
  double cog_rad = 0, sog_mps = 0;
  double length_m = 0;  ///< 0: unknown
  double cpa_m = 0, tcpa_s = 0, range_m = 0;
  double age_s = 0;     ///< since its last position report
  bool warning = false;  ///< CPA under the safety distance, still ahead in time
  bool target = false;   ///< a running dock or intercept step closes on it (not avoided)
};

/// A sample of the loop for progress display and telemetry.
struct LoopSnapshot {
  double t_s = 0;
  math::Vec2 true_pos = math::Vec2::Zero();
  double true_heading_rad = 0;
  math::Vec2 est_pos = math::Vec2::Zero();
  double est_heading_rad = 0;
  double speed_mps = 0;      ///< true speed over ground (the estimate's on live navigation)
  double est_speed_mps = 0;  ///< the navigation estimate's speed over ground
  double cmd_port_n = 0, cmd_stbd_n = 0;
  double heading_cmd_rad = 0;  ///< the heading the heading loop is given (guidance after avoidance)
  double cross_track_m = 0;
  bool cruising = false;       ///< the report's thrust figures count this cycle (≥ 30 s on a leg, ≥ 0.8 m/s)
  std::string step;         ///< current step ("" when none)
  double progress = 0;      ///< 0..1 of the planned length
  double eta_s = 0;         ///< estimated mission time left
  double step_progress = 0;  ///< 0..1 of the current motion step (its path's length; 0 when not a path)
  double step_eta_s = -1;    ///< estimated time left of the current step; < 0 unknown
  bool paused = false;
  bool holding = false;      ///< keeping station after the mission's end (until released)
  /// The mission is started but its start waits for navigation (SimOptions::start_now), keeping
  /// station meanwhile.
  bool waiting_for_navigation = false;
  int dock_stage = 0;        ///< the current dock step's stage (1 approach .. 4 docked); 0 when not docking
  /// The battery (supervisor.battery): state of charge 0..1, energy left, what the way home
  /// needs now plus the reserve, endurance at the last minute's mean power. NaN without a
  /// battery in the vehicle file; endurance NaN until a power is known.
  double battery_soc = std::numeric_limits<double>::quiet_NaN();
  double battery_remaining_wh = std::numeric_limits<double>::quiet_NaN();
  double battery_needed_wh = std::numeric_limits<double>::quiet_NaN();
  double battery_endurance_s = std::numeric_limits<double>::quiet_NaN();
  /// The contact task's tracks (the first contact_count entries), refreshed at its rate.
  std::array<ContactView, tasks::ContactTracker::kMaxContacts> contacts{};
  std::size_t contact_count = 0;
  double safety_distance_m = 0;  ///< what a contact's warning is judged against
};

/// What a checkpoint restores without replay (a run with real drivers in the loop): the net,
/// the steps, their clocks, the loop time and the running behaviours' progress. The filters
/// start again from the sensors; the simulated plant (if any) from the checkpoint's pose.
struct RunnerState {
  engine::ExecutorSnapshot executor;
  std::vector<StepRecord> steps;
  std::vector<double> step_clocks_s;
  /// Running primitive steps (compiled index) and the path segment being flown, if a path.
  std::vector<std::pair<std::size_t, std::optional<std::size_t>>> running;
  std::vector<RecordedInput> inputs;
  std::vector<RecordedContact> contacts;
  std::uint64_t cycles = 0;
  double t_s = 0;
  std::uint64_t last_seq = 0;
  math::Vec2 pos_ned_m = math::Vec2::Zero();  ///< where the (simulated) vehicle was
  double heading_rad = 0;
  double energy_used_j = 0;  ///< drawn from the battery so far
  bool battery_low = false;  ///< the battery supervisor has fired (latched)
  bool nav_degraded = false;  ///< the navigation supervisor has fired and not yet recovered
  bool actuator_fault = false;  ///< the actuator monitor has raised actuators.fault (latched)
  /// The start gate: the start not yet posted (it waits for navigation), or the log time at which
  /// it was. A checkpoint taken while waiting restores to waiting, the wait counted on.
  bool start_pending = false;
  double start_wait_s = 0;
  /// The system tasks' states (SystemTask::snapshot), with state(true) only: the loop's by task
  /// name ("nav.ekf", "control.heading", ...), a running step's as "<step id>/<task name>", and
  /// the runner's own as kRunnerStateName (the report's accumulators, the supervisors' latches,
  /// a simulated plant's velocity). restore() feeds each back to its task; one that does not
  /// fit is logged (an `alarm` "restore.task_state") and that task goes on from its fresh
  /// start, as after a reboot.
  std::vector<std::pair<std::string, tasks::TaskSnapshot>> tasks;
};
inline constexpr const char* kRunnerStateName = "runner";

/// Runs a compiled mission against the simulated vehicle, faster than real time (the caller
/// paces it for real time). One thread; cycle() is the loop body.
class MissionRunner final : public engine::ExecutorHost, public engine::ExecutorObserver {
 public:
  MissionRunner(const missions::CompiledMission& mission, const drivers::VehicleDefinition& vehicle, SimOptions options);
  ~MissionRunner() override;
  MissionRunner(const MissionRunner&) = delete;
  MissionRunner& operator=(const MissionRunner&) = delete;

  /// Queues an operator event ("pause", "resume", "abort", or a kInput*) from `from`; read at
  /// the next cycle, and logged with detail {"from": from} (detail {} when `from` is empty).
  /// Every posted event is recorded with the cycle that read it (inputs()): with the seed, the
  /// options and the recorded contacts, that is all a replay needs to reproduce the run exactly.
  void post(std::string event, std::string from = {}, std::string arg = {});
  /// Queues a contact report from outside the loop (the API), read at the next cycle, and
  /// records it with that cycle (recorded_contacts()). Control thread only (runtime::Vehicle
  /// hands reports over through its inputs). More than ContactTracker::kQueue before a cycle
  /// are dropped (and not recorded). Allocates only when the record outgrows its reserve.
  void push_contact(const tasks::ContactReport& report);
  /// The contact reports pushed so far, with the cycle that read them.
  [[nodiscard]] const std::vector<RecordedContact>& recorded_contacts() const noexcept { return contact_inputs_; }
  [[nodiscard]] const tasks::ContactTracker& contacts() const noexcept { return contacts_; }
  /// The actuator monitor (the fading filter and its thruster fault detector).
  [[nodiscard]] const tasks::FadingFilterTask& actuator_monitor() const noexcept { return fkf_; }
  /// Appends an entry to the event log (kind "resumed", "alarm", "operator", ...) at the
  /// current time, with the next seq. Not an event of the net. Allocates only when the log
  /// outgrows its reserve (kLogReserve).
  void note(std::string_view kind, std::string_view name, std::string_view step = {});
  /// Logs a `resumed` entry now (before the next cycle) and records it as an input of that
  /// cycle (kInputResumed, `how` as its argument): a replay calls this again at the same cycle,
  /// so that a run resumed once can be resumed again.
  void resumed(std::string how);
  /// Operator events read so far, with the cycle (0-based) that read them and their sender.
  [[nodiscard]] const std::vector<RecordedInput>& inputs() const noexcept { return inputs_; }
  /// Cycles run so far.
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycles_; }
  [[nodiscard]] const std::vector<StepRecord>& steps() const noexcept { return records_; }
  /// The state to checkpoint for a restore (RunnerState); with `with_tasks`, also the system
  /// tasks' and the runner's own (RunnerState::tasks). Allocates.
  [[nodiscard]] RunnerState state(bool with_tasks = false) const;
  /// Continues from `state` (taken from a runner of the same mission): before the first
  /// cycle only. Throws std::invalid_argument if it does not fit the mission. The contact
  /// tracker starts again from the last recorded report of each vessel not yet stale.
  void restore(const RunnerState& state);

  /// Health and timing of the loop's system tasks (and the drivers', if any). Allocates: not
  /// for the loop itself.
  [[nodiscard]] std::vector<TaskHealth> task_health() const;
  /// One control period. Returns false once the mission has ended (or the time limit hit).
  bool cycle();
  /// After the end: one control period of station keeping where the mission ended (or, once
  /// released, zero thrust). The net no longer runs; nothing is scored but the hold distance.
  void hold_cycle();
  /// Stops holding station: the thrusters are commanded to zero from the next period, on
  /// purpose (logged as an "operator" entry "release", detail {"from": from} unless empty).
  void release(std::string_view from = {});
  [[nodiscard]] bool holding() const noexcept { return finished_ && !released_; }
  /// Mission time at which the mission ended (valid once finished()).
  [[nodiscard]] double end_time_s() const noexcept { return end_t_s_; }
  /// Runs cycles until the end; `progress` (if set) is called every `every_cycles` cycles.
  RunReport run(const std::function<void(const LoopSnapshot&)>& progress = {}, std::uint64_t every_cycles = 500);

  [[nodiscard]] const LoopSnapshot& snapshot() const noexcept { return snap_; }
  /// The navigation estimate the loop used this cycle.
  [[nodiscard]] const math::NavState& nav() const noexcept { return nav_; }
  [[nodiscard]] RunReport report() const;
  /// The run log: fixed-size entries (log_entry.hpp), kLogReserve of them reserved up front.
  [[nodiscard]] const std::vector<LogEntry>& log() const noexcept { return log_; }
  /// Log entries reserved when the runner is built: logging never allocates below this.
  static constexpr std::size_t kLogReserve = 4096;
  /// At most this many track points are kept (reserved up front: sampling never allocates).
  /// Past it the tracks keep every other point and go on at half the rate, so a run of any
  /// length is covered: one point a second for the first 4.5 hours.
  static constexpr std::size_t kTrackCapacity = 16384;
  /// True track and estimated track, one point a second (see kTrackCapacity).
  [[nodiscard]] const std::vector<math::Vec2>& true_track() const noexcept { return true_track_; }
  [[nodiscard]] const std::vector<math::Vec2>& est_track() const noexcept { return est_track_; }
  /// Thrust, cross-track and heading, one sample a second (with the tracks).
  [[nodiscard]] const std::vector<TraceSample>& trace() const noexcept { return trace_; }
  [[nodiscard]] double time_s() const noexcept { return t_s_; }
  [[nodiscard]] bool finished() const noexcept { return finished_; }
  [[nodiscard]] const engine::Executor& executor() const noexcept { return *executor_; }

 private:
  // ExecutorHost
  bool guard(engine::LabelId, engine::TransitionId) override { return true; }
  void action(engine::LabelId action, engine::TransitionId t) override;
  // ExecutorObserver
  void on_fired(engine::TransitionId t, std::uint64_t seq) noexcept override;
  void on_event_dropped(engine::LabelId e) noexcept override;

  void post_now(engine::LabelId event);
  /// A new entry of the log (the next seq, now); its detail "{}" until written.
  LogEntry& append(std::string_view kind, std::string_view name, std::string_view step = {});
  /// The net's label called `name`, without allocating (label_index_).
  [[nodiscard]] std::optional<engine::LabelId> find_event(std::string_view name) const noexcept;
  std::vector<std::pair<std::string_view, engine::LabelId>> label_index_;  ///< sorted by name
  std::optional<engine::LabelId> action_stop_;
  /// An operator input read this cycle: into the net, the link supervisor, or the log.
  void apply_input(const RecordedInput& input);
  /// kInputLinkLost / kInputLinkRegained: the plan's on_link_lost.
  void link_input(std::string_view input);
  bool link_hold_ = false;  ///< the mission is paused because the link was lost
  /// True if the net took it; logged with detail {"from": from} (or {} when empty).
  bool post_now(std::string_view event, std::string_view from = {});
  /// The scheduler: a task runs when its absolute deadline has come (period from its declared
  /// TaskTiming, no drift), its execution time is measured against its budget, and its Fault
  /// events become the net event `fault_event` (a supervisor event: the mission preempts to
  /// on_abort) instead of anything thrown.
  struct TaskSlot {
    tasks::SystemTask* task = nullptr;
    const char* name = "";
    std::optional<engine::LabelId> fault_event;
    math::Duration period{}, budget{};
    math::Time next{};
    std::array<float, 128> exec_us{};
    std::size_t samples = 0;
    std::uint64_t runs = 0, overruns = 0, faults = 0;
    const char* reason = "";
  };
  template <class F>
  bool run_task(TaskSlot& slot, F&& update);
  void sense_and_estimate();
  void supervise();
  void guide();
  void control_actuate(const tasks::GuidanceCommand& g);
  void account();
  void end_run(bool time_limited);
  int step_of(engine::TransitionId t) const;
  /// Builds every step's behaviour (MissionRunner's constructor: the mission's load).
  void prepare_behaviours();
  /// Starts step i's prepared behaviour from where the vehicle is now; schedules it.
  void start_behaviour(std::size_t i, std::optional<std::size_t> resume_segment, bool resumed) noexcept;
  /// A new behaviour's period (its tasks' fastest) and first deadline (now).
  void schedule(std::size_t step);
  /// Where the vehicle is: the simulator's truth, or the estimate on live navigation.
  math::Vec2 position() const noexcept;
  math::Vec2 est_position() const noexcept;

  const missions::CompiledMission& mission_;
  const missions::Plan& plan_;
  drivers::VehicleDefinition vehicle_;
  SimOptions options_;
  math::Duration dt_;
  double dt_s_ = 0.02;
  double t_s_ = 0;
  double time_limit_s_ = 0;
  double planned_length_m_ = 1;
  double planned_duration_s_ = 1;
  double max_speed_mps_ = 1;  ///< the model's top speed (computed once: it solves the surge balance)
  double max_turn_rate_rps_ = 0.5;  ///< the model's sustainable turn rate
  tasks::TurnRateCurve turn_curve_;  ///< the heading loop's sustainable turn rate against speed
  bool live_ = false;     ///< navigation from real sensors: no simulated plant
  math::Time now_{};      ///< the loop's clock (mission time)

  drivers::SimulatedVehicle sim_;
  drivers::SimulatedSensorSuite sensors_;
  tasks::EkfNavigationTask ekf_;
  tasks::ComplementaryNavigationTask cf_;
  tasks::HeadingController heading_;
  tasks::SpeedController speed_;
  tasks::ThrustAllocation allocation_;
  tasks::StationKeeping hold_;  ///< paused and after the end
  /// Between the running step's law and the controllers (plan obstacles, the path ahead).
  tasks::ObstacleAvoidance avoid_;
  std::vector<tasks::Obstacle> obstacles_;  ///< the plan's, moved to their place each period
  double avoid_horizon_m_ = 150;  ///< how much of the path ahead is tested
  bool avoiding_ = false;
  bool emergency_ = false;
  /// The battery supervisor, at the control period (every thrust sample counts).
  tasks::BatteryMonitor battery_;
  bool battery_low_reported_ = false, battery_empty_reported_ = false;
  std::optional<engine::LabelId> ev_battery_low_;
  /// The actuator monitor: the adaptive fading filter of REFERENCE.md §4, whose fault
  /// detector raises actuators.fault.
  tasks::FadingFilterTask fkf_;
  std::size_t fault_next_ = 0;  ///< next of options_.thruster_faults to inject
  bool actuator_fault_restored_ = false;  ///< restored from a checkpoint that had raised it
  void supervise_battery();
  /// Navigation supervisor: the position's 1 σ over the vehicle's limit (or no valid
  /// estimate) for the plan's nav_timeout_s raises navigation.degraded (the plan's
  /// on_nav_degraded); a good position again recovers it.
  void supervise_navigation();
  std::optional<engine::LabelId> ev_nav_degraded_;
  double nav_bad_since_s_ = -1;  ///< mission time the position became bad; < 0: good
  /// The drivers' health changes into the run log (alarm driver.degraded, note driver.recovered).
  void log_driver_health();
  bool nav_degraded_ = false;
  bool nav_hold_ = false;  ///< the mission is paused because navigation is degraded
  std::size_t outage_next_ = 0;
  /// The vessels around (plan contacts as AIS in simulation, the API, gpsd) and COLREGs.
  tasks::ContactTracker contacts_;
  tasks::ColregsAvoidance colregs_;
  std::vector<SimulatedContact> sim_contacts_;
  std::vector<tasks::ContactReport> external_contacts_;  ///< push_contact(), for the next cycle
  double safety_distance_m_ = 0;
  bool colregs_active_ = false;
  void track_contacts();
  void log_contacts();
  /// After a restore: the recorded contacts' last reports, into the next cycle's queue.
  void refeed_recent_contacts();
  /// The runner's own restorable state (RunnerState::tasks' kRunnerStateName entry).
  [[nodiscard]] tasks::TaskSnapshot own_snapshot() const;
  tasks::RestoreResult restore_own(const tasks::TaskSnapshot& s) noexcept;
  /// Feeds `snapshot` to `task`, logging an alarm "restore.task_state" if it does not fit.
  /// False (and an alarm logged) when the snapshot does not fit: the task goes on from its start.
  bool restore_task(tasks::SystemTask& task, const std::string& name, const tasks::TaskSnapshot& snapshot);
  /// After a restore: the snapshots of the running steps' tasks, for when their behaviours are
  /// re-created ("<step id>/<task name>").
  std::vector<std::pair<std::string, tasks::TaskSnapshot>> restart_tasks_;
  [[nodiscard]] const std::string& current_step_id() const noexcept;
  std::array<std::uint32_t, tasks::ContactTracker::kMaxContacts> logged_ids_{};  ///< tracks the log has announced
  double next_contacts_log_s_ = 0;
  /// ekf, cf, heading, speed, allocation, guidance (the running behaviours), hold, avoid,
  /// contacts, colregs, battery, the fading filter (actuator monitor).
  std::array<TaskSlot, 12> slots_{};
  static constexpr std::size_t kAvoidSlot = 7;
  static constexpr std::size_t kContactsSlot = 8;
  static constexpr std::size_t kColregsSlot = 9;
  static constexpr std::size_t kBatterySlot = 10;
  static constexpr std::size_t kFadingSlot = 11;
  void avoid(std::size_t motion_step);
  std::unique_ptr<engine::Executor> executor_;

  /// Per compiled step: its resolved arguments and its behaviour (built once, when the mission
  /// is loaded), that behaviour while the step runs (else null), its net events (interned).
  std::vector<primitives::StepArgs> args_;
  std::vector<std::unique_ptr<primitives::Behaviour>> prepared_;
  std::vector<primitives::Behaviour*> behaviours_;
  std::vector<math::Duration> behaviour_period_;  ///< by step: its tasks' fastest period
  std::vector<math::Time> behaviour_next_;        ///< by step: its next update (absolute deadline)
  std::vector<tasks::GuidanceCommand> last_command_;  ///< by step: its last command
  struct StepEvents {
    std::optional<engine::LabelId> done, failed, timeout;
  };
  std::vector<StepEvents> step_events_;
  /// A plan target: scripted (the simulated range-bearing sensor sees it) or bound to a
  /// contact; in simulation, which scripted vessel a bound one is (its truth scores the step).
  struct PlanTargetSource {
    std::string name;
    std::unique_ptr<SimulatedTarget> scripted;
    std::unique_ptr<ContactTarget> contact;
    int sim_contact = -1;  ///< index into sim_contacts_, or -1
    PlanTargetSource();
    PlanTargetSource(PlanTargetSource&&) noexcept;
    ~PlanTargetSource();
  };
  std::vector<PlanTargetSource> targets_;
  std::vector<int> step_target_;  ///< index into targets_, or -1
  /// The truth of step i's target (simulation only; false when unknown or live).
  bool target_truth(std::size_t step, math::Vec2& pos, math::Vec2& vel) const noexcept;
  /// The contact (id) a running dock or intercept step closes on, 0 if none.
  [[nodiscard]] std::uint32_t closing_contact() const noexcept;
  /// The contact neither avoided nor scored as a vessel to keep clear of: the one a running
  /// dock or intercept step closes on, and after the step, until the vehicle is clear of it
  /// again (range over the COLREGs separation: the vehicle ends such a step beside it).
  void update_excluded_contact() noexcept;
  std::uint32_t excluded_contact_ = 0;
  std::vector<primitives::TransitionRole> roles_;  ///< by transition
  std::vector<missions::Point2> fence_;
  std::optional<engine::LabelId> ev_geofence_, ev_time_exceeded_, ev_nav_fault_, ev_control_fault_, ev_actuators_fault_;
  std::vector<StepRecord> records_;
  std::vector<double> step_clock_s_;                        ///< running time of each step (frozen while paused)
  /// After a restore: behaviours to re-create (with their path segment) once navigation is valid.
  std::vector<std::pair<std::size_t, std::optional<std::size_t>>> restart_;
  /// The start (from options_.started_by) is to be posted at the next cycle, or once
  /// navigation is ready (start_gate()).
  bool start_pending_ = false;
  /// The start gate (SimOptions::start_now): true while the start waits for navigation; the
  /// log time of the start once posted.
  bool waiting_for_nav_ = false;
  double start_wait_s_ = 0;
  /// True when the start may be posted this cycle; logs nav.waiting, nav.ready, nav.not_ready.
  bool start_gate();
  /// The start waits for navigation (start_pending_ and not SimOptions::start_now).
  [[nodiscard]] bool gating() const noexcept { return start_pending_ && !options_.start_now; }
  /// The plan's timeline: seconds since the mission's start (0 until it is posted).
  [[nodiscard]] double plan_t_s() const noexcept { return start_pending_ ? 0.0 : t_s_ - start_wait_s_; }
  std::deque<RecordedInput> posted_;         ///< post()ed events for the next cycle (cycle unset)
  std::vector<RecordedInput> inputs_;
  std::vector<RecordedContact> contact_inputs_;
  std::vector<engine::LabelId> pending_;     ///< from behaviours and supervisors, posted next cycle
  std::vector<std::string> io_events_;       ///< from the drivers
  std::size_t scripted_next_ = 0;
  std::vector<LogEntry> log_;
  std::uint64_t seq_ = 0;
  math::ThrusterCommand command_{};
  math::NavState nav_{};
  tasks::GuidanceCommand guidance_{};  ///< the running behaviours' last command
  std::size_t current_ = SIZE_MAX;     ///< step shown as current
  double current_progress_ = 0;
  LoopSnapshot snap_;
  bool finished_ = false;
  bool released_ = false;
  bool geofence_reported_ = false;
  bool time_reported_ = false;
  bool was_outside_ = false;
  std::optional<math::Vec2> hold_point_;  ///< while paused or after the end: station to hold
  bool hold_anchored_ = false;            ///< the vehicle has come to rest at hold_point_
  math::Vec2 end_pos_ = math::Vec2::Zero();
  double end_t_s_ = 0;

  // Report accumulators
  double track_length_ = 0;
  double xt_sum2_ = 0, xt_max_ = 0;
  std::uint64_t xt_n_ = 0;
  struct CrossTrack {
    double sum2 = 0, max = 0;
    std::uint64_t n = 0;
  };
  std::vector<CrossTrack> step_xt_;  ///< by compiled step index
  double nav_sum2_ = 0;
  std::uint64_t nav_n_ = 0;
  /// Thrust statistics (RunReport::thrust_*): this cycle is on a scored straight leg, since
  /// leg_start_s_ (segment leg_segment_), and cruising on it.
  bool on_leg_ = false, was_on_leg_ = false, cruising_ = false;
  double leg_start_s_ = 0;
  std::size_t leg_segment_ = SIZE_MAX;
  struct ThrustStats {
    double diff_sum = 0, diff_sum2 = 0, rate_sum2 = 0;
    std::uint64_t n = 0, rate_n = 0;
    int reversals = 0;
    std::array<int, 2> sign{};  ///< last significant sign of port, starboard
    bool have_last = false;
    math::ThrusterCommand last{};
  } thrust_stats_;
  void account_thrust() noexcept;
  std::optional<double> min_obstacle_;
  std::optional<double> min_contact_;
  std::vector<std::pair<double, double>> contact_min_;  ///< by simulated contact: closest distance, its time
  int breaches_ = 0;
  std::uint64_t cycles_ = 0;
  double wall_s_ = 0;
  std::optional<bool> docked_;
  std::optional<double> dock_rel_speed_, miss_distance_, hold_after_max_;
  bool time_limited_ = false;
  std::vector<math::Vec2> true_track_, est_track_;
  std::vector<TraceSample> trace_;
  double last_track_t_ = -1;
  double track_period_s_ = 1.0;  ///< doubles each time the tracks reach kTrackCapacity
  math::Vec2 last_pos_ = math::Vec2::Zero();
};

}  // namespace gannet::runtime
