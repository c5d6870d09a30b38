#include "gannet/runtime/mission_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <utility>

#include "gannet/math/angles.hpp"
#include "gannet/math/energy.hpp"
#include "gannet/missions/survey_grid.hpp"
#include "gannet/primitives/primitive.hpp"
#include "gannet/runtime/contact_target.hpp"
#include "gannet/runtime/simulated_contact.hpp"
#include "gannet/runtime/simulated_target.hpp"
#include "gannet/runtime/vehicle_io.hpp"

namespace gannet::runtime {

namespace {

math::Duration seconds(double s) { return std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

using primitives::TransitionRole;

const std::string kNoStep;

/// How far back inside the geofence the estimate must be before a breach can fire again.
constexpr double kGeofenceRearm_m = 10.0;

/// Below this surge speed the vehicle counts as at rest (where a hold anchors its station).
constexpr double kRestSpeed_mps = 0.25;
/// Thrust statistics (RunReport::thrust_*) count a leg as cruised from this long after it began
/// (the capture of the leg is a manoeuvre), at this surge speed and above.
constexpr double kCaptureTime_s = 30.0;
constexpr double kCruiseSpeed_mps = 0.8;
/// While the start waits for navigation, the hold stems the estimated current only once its
/// σ is below this (the complementary filter's validity): an estimate still converging from
/// 0 ± 0.5 m/s would turn the bow after it, in still water too.
constexpr double kTrustedCurrentSigma_mps = 0.1;

/// The start gate's figures of `nav` into a detail (nlohmann::json's order: by key): the
/// current's and the position's 1 σ (the larger axis), null when not estimated or not valid.
void nav_sigma_fields(DetailWriter& d, const math::NavState& nav) noexcept {
  const double cur = nav.valid ? nav.current_sigma_mps.maxCoeff() : std::numeric_limits<double>::infinity();
  const double pos = nav.valid ? nav.pos_sigma_m.maxCoeff() : std::numeric_limits<double>::infinity();
  if (std::isfinite(cur)) d.field("current_sigma_mps", std::round(cur * 1000.0) / 1000.0);
  else d.null_field("current_sigma_mps");
  if (std::isfinite(pos)) d.field("position_sigma_m", std::round(pos * 100.0) / 100.0);
  else d.null_field("position_sigma_m");
}

/// A printf-formatted detail (bounded formats: they fit the entry).
[[gnu::format(printf, 2, 3)]] void print_detail(LogEntry& e, const char* format, ...) noexcept {
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(e.detail.buffer(), kLogDetailSize, format, args);
  va_end(args);
  e.detail.set_size(n < 0 ? 0 : static_cast<std::size_t>(n), n >= static_cast<int>(kLogDetailSize));
}

/// A plan step's arguments as the primitives take them (plan-format independent), with its
/// tasks' parameters resolved. Built once per mission.
primitives::StepArgs step_args(const missions::PlanStep& st) {
  primitives::StepArgs a;
  a.id = st.id;
  if (st.type != missions::PlanStep::Type::Primitive || st.kind == nullptr) return a;
  for (const auto& [k, v] : st.numbers) a.numbers[k] = v;
  for (const auto& [k, v] : st.texts) a.texts[k] = v;
  for (const auto& [k, v] : st.points)
    for (const auto& p : v) a.points[k].push_back({p.ned.north_m, p.ned.east_m});
  if (st.survey) {
    // Only the transects are straight lines to score; turns and transits are not.
    std::vector<bool> on_transect(st.survey->waypoints.size(), false);
    for (const auto& [first, last] : st.survey->transects)
      for (std::size_t i = first; i < last && i < on_transect.size(); ++i) on_transect[i] = true;
    for (std::size_t i = 0; i < st.survey->waypoints.size(); ++i)
      a.generated_path.push_back({{st.survey->waypoints[i].north_m, st.survey->waypoints[i].east_m}, !on_transect[i]});
  }
  for (const primitives::TaskUse& use : st.kind->tasks) {
    if (!use.when_param.empty() && a.text(use.when_param) != use.when_value) continue;
    static const tasks::ParamSet kNone;
    auto it = st.task_params.find(use.task);
    tasks::ParamSet resolved;
    const auto diags = primitives::resolve_task_params(use, a, {}, it == st.task_params.end() ? kNone : it->second, resolved);
    if (!diags.empty())
      throw std::invalid_argument("step " + st.id + ": task " + use.task + ": " + diags.front().to_string());
    a.task_params[use.task] = std::move(resolved);
  }
  return a;
}

}  // namespace

std::string_view step_state_name(StepState s) noexcept {
  switch (s) {
    case StepState::Pending: return "pending";
    case StepState::Running: return "running";
    case StepState::Done: return "done";
    case StepState::Failed: return "failed";
    case StepState::Aborted: return "aborted";
    case StepState::Skipped: return "skipped";
  }
  return "pending";
}

bool parse_step_state(std::string_view text, StepState& out) noexcept {
  for (StepState s : {StepState::Pending, StepState::Running, StepState::Done, StepState::Failed, StepState::Aborted,
                      StepState::Skipped})
    if (step_state_name(s) == text) {
      out = s;
      return true;
    }
  return false;
}

MissionRunner::MissionRunner(const missions::CompiledMission& mission, const drivers::VehicleDefinition& vehicle,
                             SimOptions options)
    : mission_(mission),
      plan_(*mission.plan),
      vehicle_(vehicle),
      options_(std::move(options)),
      dt_(seconds(1.0 / options_.control_rate_hz)),
      dt_s_(1.0 / options_.control_rate_hz),
      sim_(vehicle_, [&] {
        drivers::SimulationConfig c;
        c.current.mean_ned_mps = options_.current_ned_mps;
        c.seed = options_.seed;
        return c;
      }()),
      sensors_([&] {
        drivers::SensorSuiteConfig c;
        c.seed = options_.seed;
        return c;
      }()),
      ekf_(vehicle_.hull, vehicle_.thrusters),
      heading_(vehicle_.hull, vehicle_.thrusters),
      speed_(vehicle_.hull, vehicle_.thrusters),
      allocation_(vehicle_.hull, vehicle_.thrusters),
      battery_(vehicle_.hull, vehicle_.battery),
      fkf_(vehicle_.hull, vehicle_.thrusters) {
  max_speed_mps_ = vehicle_.max_speed_mps();
  {
    // The sustainable turn rate: yaw damping against the full differential moment (one
    // thruster ahead, the other astern), by bisection on the monotone damping polynomial.
    const auto& h = vehicle_.hull;
    const double moment = 0.5 * h.thruster_separation_m * (vehicle_.thrusters.max_forward_n + vehicle_.thrusters.max_reverse_n);
    double lo = 0.0, hi = 10.0;
    for (int i = 0; i < 60; ++i) {
      const double r = 0.5 * (lo + hi);
      (h.dr * r + h.dr2 * r * r + h.dr3 * r * r * r < moment ? lo : hi) = r;
    }
    max_turn_rate_rps_ = lo;
  }
  live_ = options_.io && options_.io->live_navigation();
  if (options_.io)
    options_.io->configure_health({.window_s = vehicle_.driver_window_s,
                                   .max_checksum_fraction = vehicle_.max_checksum_failures,
                                   .max_garbage_fraction = vehicle_.max_garbage,
                                   .stale_s = vehicle_.driver_stale_s});
  if (options_.io && plan_.origin_lat_deg && plan_.origin_lon_deg)
    options_.io->set_mission_origin({math::deg_to_rad(*plan_.origin_lat_deg), math::deg_to_rad(*plan_.origin_lon_deg), 0.0});
  drivers::VehicleInitialState init;
  init.pos_ned_m = {plan_.start.north_m, plan_.start.east_m};
  sim_.reset(math::Time{}, init);
  const bool complementary = vehicle_.navigation == drivers::NavigationKind::Complementary;
  for (tasks::SystemTask* t :
       std::initializer_list<tasks::SystemTask*>{&ekf_, &cf_, &heading_, &speed_, &allocation_, &fkf_}) {
    // With the complementary filter for position and current, the EKF is the 6-state §2.2
    // filter it was designed beside (heading, rates, water velocity).
    tasks::ParamSet params;
    if (t == &ekf_ && complementary) params["estimate_current"] = false;
    if (t == &fkf_) params["model_uncertainty"] = vehicle_.model_uncertainty;  // the hull's process noise
    const auto diags = t->configure(params);
    if (!diags.empty()) throw std::runtime_error("cannot configure " + std::string(t->name()) + ": " + diags[0].to_string());
    t->start(math::Time{});
  }
  {  // what the hull can turn at, for the laws that hold their speed to it (turn first, dock)
    std::array<double, tasks::TurnRateCurve::kSamples> rates{};
    const double step = max_speed_mps_ / static_cast<double>(rates.size() - 1);
    for (std::size_t i = 0; i < rates.size(); ++i) rates[i] = heading_.max_turn_rate_at(static_cast<double>(i) * step);
    turn_curve_.set(rates, step);
    speed_.set_turn_rate_curve(turn_curve_);
  }
  if (const auto diags = hold_.configure({{"radius_m", options_.hold_radius_m}}); !diags.empty())
    throw std::invalid_argument("hold radius: " + diags[0].to_string());
  {
    const auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };  // NaN is out
    if (!in(options_.start_position_sigma_m, 0.01, 100.0))
      throw std::invalid_argument("start gate: position sigma must be in [0.01, 100] m");
    if (!in(options_.start_current_sigma_mps, 0.001, 1.0))
      throw std::invalid_argument("start gate: current sigma must be in [0.001, 1] m/s");
    if (!in(options_.start_timeout_s, 0.0, 86400.0)) throw std::invalid_argument("start gate: timeout must be in [0, 86400] s");
  }
  auto label = [&](std::string_view name) { return mission_.net.find_label(name); };
  ev_geofence_ = label("geofence.breach");
  ev_time_exceeded_ = label("mission.time_exceeded");
  ev_nav_fault_ = label("navigation.fault");
  ev_control_fault_ = label("control.fault");
  ev_actuators_fault_ = label("actuators.fault");
  ev_battery_low_ = label("battery.low");
  ev_nav_degraded_ = label("navigation.degraded");
  {
    const math::Duration guidance_period = seconds(1.0 / options_.guidance_rate_hz);
    std::size_t k = 0;
    for (auto [task, fault] : std::initializer_list<std::pair<tasks::SystemTask*, std::optional<engine::LabelId>>>{
             {&ekf_, ev_nav_fault_}, {&cf_, ev_nav_fault_}, {&heading_, ev_control_fault_},
             {&speed_, ev_control_fault_}, {&allocation_, ev_control_fault_}}) {
      TaskSlot& slot = slots_[k++];
      slot.task = task;
      slot.name = task->name().data();
      slot.fault_event = fault;
      slot.period = task->timing().period;
      slot.budget = task->timing().budget;
    }
    TaskSlot& guidance = slots_[5];  // the running steps' behaviours and their tasks
    guidance.name = "guidance";
    guidance.fault_event = ev_control_fault_;
    guidance.period = dt_;  // each behaviour keeps its own period (schedule())
    guidance.budget = std::chrono::microseconds(100);
    TaskSlot& hold = slots_[6];
    hold.task = &hold_;
    hold.name = "guidance.hold";
    hold.fault_event = ev_control_fault_;
    hold.period = guidance_period;
    hold.budget = std::chrono::microseconds(20);
    TaskSlot& avoid = slots_[kAvoidSlot];
    avoid.task = &avoid_;
    avoid.name = "guidance.avoid";
    avoid.period = guidance_period;  // no fault event: its emergency stop is an alarm, not an abort
    avoid.budget = std::chrono::microseconds(20);
    TaskSlot& contacts = slots_[kContactsSlot];
    contacts.task = &contacts_;
    contacts.name = "track.contacts";
    contacts.period = contacts_.timing().period;
    contacts.budget = contacts_.timing().budget;
    TaskSlot& colregs = slots_[kColregsSlot];
    colregs.task = &colregs_;
    colregs.name = "guidance.colregs";
    colregs.period = guidance_period;
    colregs.budget = std::chrono::microseconds(30);
    TaskSlot& fading = slots_[kFadingSlot];
    fading.task = &fkf_;
    fading.name = "nav.fading_kf";
    fading.fault_event = ev_actuators_fault_;  // its detector: a thruster that lost effectiveness
    fading.period = fkf_.timing().period;
    fading.budget = fkf_.timing().budget;
    TaskSlot& battery = slots_[kBatterySlot];
    battery.task = &battery_;
    battery.name = "supervisor.battery";
    battery.period = dt_;  // no fault event: the runner raises battery.low with its figures
    battery.budget = std::chrono::microseconds(10);
  }
  // The battery supervisor: the way home is to the plan's home (default its start) at the
  // plan's speed limit or the model's top speed.
  {
    const double top = std::min(max_speed_mps_, plan_.limits.max_speed_mps.value_or(max_speed_mps_));
    tasks::ParamSet p{{"home_north_m", plan_.home.north_m},
                      {"home_east_m", plan_.home.east_m},
                      {"max_speed_mps", std::max(0.05, top)},
                      {"return_speed_mps", std::min(top, plan_.limits.return_speed_mps.value_or(0.0))},
                      {"initial_charge", options_.battery_charge}};
    if (const auto diags = battery_.configure(p); !diags.empty())
      throw std::invalid_argument("battery supervisor: " + diags[0].to_string());
    battery_.start(math::Time{});
  }
  // Collision avoidance against the plan's obstacles: the hull (a disc of half its length)
  // keeps limits.safety_distance_m (default three lengths) from an obstacle's edge.
  {
    const double safety_distance_m =
        plan_.limits.safety_distance_m.value_or(missions::kDefaultSafetyLengths * vehicle_.length_m);
    avoid_horizon_m_ = std::max(150.0, 60.0 * max_speed_mps_);  // a minute ahead at top speed
    tasks::ParamSet p{{"clearance_m", safety_distance_m},
                      {"hull_radius_m", 0.5 * vehicle_.length_m},
                      {"lookahead_m", avoid_horizon_m_},
                      {"detection_range_m", avoid_horizon_m_}};
    if (const auto diags = avoid_.configure(p); !diags.empty())
      throw std::invalid_argument("collision avoidance: " + diags[0].to_string());
    avoid_.start(math::Time{});
    safety_distance_m_ = safety_distance_m;
    snap_.safety_distance_m = safety_distance_m;
    if (const auto diags = contacts_.configure({}); !diags.empty())
      throw std::invalid_argument("contacts: " + diags[0].to_string());
    contacts_.start(math::Time{});
    tasks::ParamSet c{{"clearance_m", safety_distance_m}, {"hull_radius_m", 0.5 * vehicle_.length_m}};
    if (const auto diags = colregs_.configure(c); !diags.empty())
      throw std::invalid_argument("COLREGs avoidance: " + diags[0].to_string());
    colregs_.start(math::Time{});
  }
  if (!live_) {
    for (std::size_t k = 0; k < plan_.contacts.size(); ++k)
      sim_contacts_.emplace_back(plan_.contacts[k], k, missions::contact_mmsi(plan_, k), options_.seed * 104729u + k);
    contact_min_.assign(sim_contacts_.size(), {std::numeric_limits<double>::infinity(), -1.0});
  }
  external_contacts_.reserve(tasks::ContactTracker::kQueue);
  contact_inputs_.reserve(1024);
  for (std::size_t k = 0; k < plan_.obstacles.size() && k < tasks::ObstacleAvoidance::kMaxObstacles; ++k)
    obstacles_.push_back({static_cast<std::uint32_t>(k + 1), math::Vec2::Zero(), 2.0 * plan_.obstacles[k].radius_m, math::Vec2::Zero()});
  engine::Executor::Options eo;
  if (auto abort = mission_.net.find_label(missions::kEventAbort)) eo.fault_event = *abort;
  executor_ = std::make_unique<engine::Executor>(mission_.net, static_cast<engine::ExecutorHost*>(this), eo);
  executor_->add_observer(static_cast<engine::ExecutorObserver*>(this));
  behaviour_period_.assign(mission_.steps.size(), seconds(1.0 / options_.guidance_rate_hz));
  behaviour_next_.assign(mission_.steps.size(), math::Time{});
  last_command_.assign(mission_.steps.size(), tasks::GuidanceCommand{});
  step_clock_s_.assign(mission_.steps.size(), 0.0);
  step_xt_.assign(mission_.steps.size(), {});
  for (const auto& s : mission_.steps) records_.push_back({s.id, StepState::Pending, -1, -1});
  {
    std::uint64_t k = 0;
    for (const auto& [name, target] : plan_.targets) {
      PlanTargetSource& t = targets_.emplace_back();
      t.name = name;
      ++k;  // the seeds of scripted targets do not depend on how many are bound to contacts
      if (target.source == missions::PlanTarget::Source::Scripted) {
        t.scripted = std::make_unique<SimulatedTarget>(target, options_.seed * 7919u + k);
      } else {
        t.contact = std::make_unique<ContactTarget>(contacts_, target);
        if (const auto c = missions::scripted_contact(plan_, target); c && !live_) t.sim_contact = static_cast<int>(*c);
      }
    }
  }
  for (const auto& cs : mission_.steps) {
    args_.push_back(step_args(*cs.plan));
    step_events_.push_back({label(cs.id + ".done"), label(cs.id + ".failed"), label(cs.id + ".timeout")});
    int target = -1;
    for (std::size_t k = 0; k < targets_.size(); ++k)
      if (!args_.back().text("target").empty() && targets_[k].name == args_.back().text("target")) target = static_cast<int>(k);
    if (target >= 0) {
      PlanTargetSource& t = targets_[static_cast<std::size_t>(target)];
      args_.back().target = t.scripted ? static_cast<primitives::TargetSource*>(t.scripted.get()) : t.contact.get();
    }
    step_target_.push_back(target);
  }
  // Every step's behaviour built now (its tasks configured, its storage reserved): a step's
  // start in the loop only fills in where the vehicle is.
  prepare_behaviours();
  {
    std::size_t longest = 0;
    for (const auto& cs : mission_.steps) longest = std::max(longest, cs.id.size());
    snap_.step.reserve(longest);
  }
  // The net's events by name, for the operator's and the drivers' inputs (looked up without
  // allocating).
  const auto labels = mission_.net.labels();
  for (std::size_t k = 0; k < labels.size(); ++k) label_index_.emplace_back(labels[k], static_cast<engine::LabelId>(k));
  std::sort(label_index_.begin(), label_index_.end());
  action_stop_ = label(primitives::kActionStop);
  roles_.resize(mission_.net.transition_count(), TransitionRole::None);
  for (std::size_t t = 0; t < roles_.size() && t < mission_.transition_source.size(); ++t)
    roles_[t] = mission_.transition_source[t].role;
  for (const auto& p : plan_.limits.geofence) fence_.push_back(p.ned);
  pending_.reserve(64);
  io_events_.reserve(16);
  // The loop's records grow without allocating in a cycle: the tracks up to their bound, the
  // log and the inputs far beyond what a mission logs between two hand-overs.
  true_track_.reserve(kTrackCapacity);
  est_track_.reserve(kTrackCapacity);
  trace_.reserve(kTrackCapacity);
  log_.reserve(kLogReserve);
  inputs_.reserve(1024);
  std::sort(options_.scripted_events.begin(), options_.scripted_events.end());
  std::sort(options_.gps_outages.begin(), options_.gps_outages.end());
  std::sort(options_.thruster_faults.begin(), options_.thruster_faults.end(),
            [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  planned_length_m_ = std::max(1.0, options_.planned_length_m);
  planned_duration_s_ = std::max(1.0, options_.planned_duration_s);
  time_limit_s_ = options_.time_limit_s > 0 ? options_.time_limit_s
                  : plan_.limits.max_duration_s ? *plan_.limits.max_duration_s + 600.0
                                                : 4.0 * planned_duration_s_ + 600.0;
  // Never shorter than the longest chain of step timeouts could need: a step with a timeout
  // ends by it (the limit is also not applied while a step's own timeout is still to come).
  double timeouts = 0;
  for (const auto& cs : mission_.steps)
    if (cs.plan->timeout_s) timeouts += *cs.plan->timeout_s;
  if (options_.time_limit_s <= 0) time_limit_s_ = std::max(time_limit_s_, std::min(timeouts, 4.0 * 86400.0) + 600.0);
  last_pos_ = init.pos_ned_m;
  start_pending_ = true;  // gannet sim starts the mission at once
}

MissionRunner::~MissionRunner() = default;
MissionRunner::PlanTargetSource::PlanTargetSource() = default;
MissionRunner::PlanTargetSource::PlanTargetSource(PlanTargetSource&&) noexcept = default;
MissionRunner::PlanTargetSource::~PlanTargetSource() = default;

bool MissionRunner::target_truth(std::size_t step, math::Vec2& pos, math::Vec2& vel) const noexcept {
  if (live_ || step >= step_target_.size() || step_target_[step] < 0) return false;
  const PlanTargetSource& t = targets_[static_cast<std::size_t>(step_target_[step])];
  if (t.scripted) {
    t.scripted->truth(plan_t_s(), pos, vel);
    return true;
  }
  if (t.sim_contact < 0) return false;
  sim_contacts_[static_cast<std::size_t>(t.sim_contact)].truth(plan_t_s(), pos, vel);
  return true;
}

void MissionRunner::update_excluded_contact() noexcept {
  if (const std::uint32_t c = closing_contact(); c != 0) {
    excluded_contact_ = c;
    return;
  }
  if (excluded_contact_ == 0) return;
  const tasks::ContactTrack* t = contacts_.find(excluded_contact_);
  const double other = t != nullptr && std::isfinite(t->length_m) ? 0.5 * t->length_m : 10.0;
  const double separation = safety_distance_m_ + 0.5 * vehicle_.length_m + other;
  if (t == nullptr || !t->has_state || !nav_.valid || (t->pos_ned_m - nav_.pos_ned_m).norm() > separation) excluded_contact_ = 0;
}

std::uint32_t MissionRunner::closing_contact() const noexcept {
  for (std::size_t i = 0; i < behaviours_.size(); ++i)
    if (behaviours_[i] && step_target_[i] >= 0)
      if (const auto& t = targets_[static_cast<std::size_t>(step_target_[i])]; t.contact) return t.contact->id();
  return 0;
}

void MissionRunner::post(std::string event, std::string from, std::string arg) {
  posted_.push_back({0, std::move(event), std::move(from), std::move(arg)});
}

template <class F>
bool MissionRunner::run_task(TaskSlot& slot, F&& update) {
  if (now_ < slot.next) return false;
  // Absolute deadlines: the next run is one period after this one was due, not after now; a
  // task more than a period late has missed deadlines (counted) and restarts from now.
  slot.next += slot.period;
  if (slot.next <= now_) {
    if (slot.runs > 0) ++slot.overruns;
    slot.next = now_ + slot.period;
  }
  const bool measure = options_.task_timing_every <= 1 || slot.runs % options_.task_timing_every == 0;
  ++slot.runs;
  if (measure) {
    const auto t0 = std::chrono::steady_clock::now();
    update();
    const auto spent = std::chrono::steady_clock::now() - t0;
    slot.exec_us[slot.samples++ % slot.exec_us.size()] = std::chrono::duration<float, std::micro>(spent).count();
    if (spent > slot.budget) ++slot.overruns;
  } else {
    update();
  }
  if (slot.task == nullptr) return true;
  tasks::TaskEvent e;
  while (slot.task->poll_event(e)) {
    if (e.kind == tasks::TaskEventKind::Fault || e.kind == tasks::TaskEventKind::Failed) {
      ++slot.faults;
      slot.reason = e.code.empty() ? "fault" : e.code.data();
      if (slot.fault_event) {
        // The alarm names the task and what it detected; the supervisor event follows.
        const std::string_view event = mission_.net.label(*slot.fault_event);
        print_detail(append("alarm", slot.reason), "{\"task\":\"%s\",\"event\":\"%.*s\"}", slot.name,
                     static_cast<int>(event.size()), event.data());
        pending_.push_back(*slot.fault_event);
      }
    }
  }
  return true;
}

RunnerState MissionRunner::state(bool with_tasks) const {
  RunnerState st;
  if (with_tasks) {
    for (const tasks::SystemTask* t : std::initializer_list<const tasks::SystemTask*>{&ekf_, &cf_, &heading_, &speed_, &fkf_, &battery_, &hold_, &avoid_, &contacts_, &colregs_})
      if (tasks::TaskSnapshot snap = t->snapshot(); snap.version != 0) st.tasks.emplace_back(std::string(t->name()), std::move(snap));
    for (std::size_t i = 0; i < behaviours_.size(); ++i) {
      if (!behaviours_[i]) continue;
      for (const tasks::SystemTask* t : behaviours_[i]->tasks())
        if (tasks::TaskSnapshot snap = t->snapshot(); snap.version != 0)
          st.tasks.emplace_back(records_[i].id + "/" + std::string(t->name()), std::move(snap));
    }
    for (const auto& entry : restart_tasks_) st.tasks.push_back(entry);  // restored, behaviour not yet re-created
    st.tasks.emplace_back(kRunnerStateName, own_snapshot());
  }
  st.executor = executor_->snapshot();
  st.steps = records_;
  st.step_clocks_s = step_clock_s_;
  for (std::size_t i = 0; i < behaviours_.size(); ++i)
    if (behaviours_[i]) st.running.emplace_back(i, behaviours_[i]->path_segment());
  for (const auto& r : restart_) st.running.push_back(r);  // restored, not yet re-created
  st.inputs = inputs_;
  st.contacts = contact_inputs_;
  st.cycles = cycles_;
  st.t_s = t_s_;
  st.last_seq = seq_;
  st.pos_ned_m = position();
  st.heading_rad = live_ ? nav_.heading_rad : sim_.truth().heading_rad;
  st.energy_used_j = battery_.used_j();
  st.battery_low = battery_low_reported_;
  st.nav_degraded = nav_degraded_;
  st.actuator_fault = slots_[kFadingSlot].faults > 0 || actuator_fault_restored_;
  st.start_pending = start_pending_;
  st.start_wait_s = start_wait_s_;
  return st;
}

void MissionRunner::restore(const RunnerState& st) {
  if (cycles_ != 0) throw std::invalid_argument("restore: only before the first cycle");
  if (st.steps.size() != records_.size() || st.step_clocks_s.size() != step_clock_s_.size())
    throw std::invalid_argument("restore: the state is of another mission (step count differs)");
  for (std::size_t i = 0; i < records_.size(); ++i)
    if (st.steps[i].id != records_[i].id) throw std::invalid_argument("restore: step " + st.steps[i].id + " is not in this mission");
  for (const auto& [i, seg] : st.running)
    if (i >= behaviours_.size()) throw std::invalid_argument("restore: running step index out of range");
  executor_->restore(st.executor);  // throws if the marking does not fit the net
  records_ = st.steps;
  step_clock_s_ = st.step_clocks_s;
  restart_ = st.running;
  inputs_ = st.inputs;
  contact_inputs_ = st.contacts;
  cycles_ = st.cycles;
  t_s_ = st.t_s;
  seq_ = st.last_seq;
  now_ = math::Time{} + dt_ * static_cast<math::Duration::rep>(st.cycles);
  // Started: the start of the first run is in the restored marking. Still waiting for
  // navigation: the gate goes on waiting (the filters start again from the sensors), the wait
  // counted from the run's first cycle.
  start_pending_ = st.start_pending;
  start_wait_s_ = st.start_wait_s;
  while (scripted_next_ < options_.scripted_events.size() && options_.scripted_events[scripted_next_].first < plan_t_s())
    ++scripted_next_;
  drivers::VehicleInitialState init;
  init.pos_ned_m = st.pos_ned_m;
  init.heading_rad = st.heading_rad;
  sim_.reset(now_, init);
  last_pos_ = st.pos_ned_m;
  battery_.set_used_j(st.energy_used_j);
  battery_low_reported_ = st.battery_low;
  nav_degraded_ = st.nav_degraded;
  // The filters start again from the sensors; a thruster fault already raised (and acted on:
  // the marking is past it) is not raised a second time when the monitor finds it again.
  actuator_fault_restored_ = st.actuator_fault;
  if (actuator_fault_restored_) slots_[kFadingSlot].fault_event.reset();
  refeed_recent_contacts();
  // The tasks' own states: the filters continue with their state and covariance (the next
  // live fixes correct them), the integrators and latches where they were. A running step's
  // tasks are fed when its behaviour is re-created (guide()).
  restart_tasks_.clear();
  for (const auto& [name, snap] : st.tasks) {
    if (name == kRunnerStateName) {
      if (const tasks::RestoreResult r = restore_own(snap); r != tasks::RestoreResult::Ok) {
        DetailWriter d(append("alarm", "restore.task_state").detail);
        d.field("task", kRunnerStateName);
        d.field("reason", tasks::restore_result_name(r));
        d.finish();
      }
      continue;
    }
    if (name.find('/') != std::string::npos) {
      restart_tasks_.emplace_back(name, snap);
      continue;
    }
    bool found = false;
    for (tasks::SystemTask* t : std::initializer_list<tasks::SystemTask*>{&ekf_, &cf_, &heading_, &speed_, &fkf_, &battery_, &hold_, &avoid_, &contacts_, &colregs_})
      if (t->name() == name) {
        found = true;
        // hold_ runs only while paused: it starts again. The tracker, once restored, has
        // every track already: the recent reports fed again for a restart would count twice.
        if (t->running() && restore_task(*t, name, snap) && t == &contacts_) external_contacts_.clear();
      }
    if (!found) {
      DetailWriter d(append("alarm", "restore.task_state").detail);
      d.field("task", name);
      d.field("reason", "task.unknown");
      d.finish();
    }
  }
}

bool MissionRunner::restore_task(tasks::SystemTask& task, const std::string& name, const tasks::TaskSnapshot& snapshot) {
  const tasks::RestoreResult r = task.restore(snapshot);
  if (r == tasks::RestoreResult::Ok) return true;
  // Not fatal: this task goes on from its fresh start, as it did before tasks were restored.
  DetailWriter d(append("alarm", "restore.task_state").detail);
  d.field("task", name);
  d.field("reason", tasks::restore_result_name(r));
  d.field("values", static_cast<std::uint64_t>(snapshot.values.size()));
  d.finish();
  return false;
}

tasks::TaskSnapshot MissionRunner::own_snapshot() const {
  tasks::TaskSnapshot s{.version = 1, .values = {}};
  tasks::StateWriter out(s.values);
  // The report's accumulators.
  out.put(track_length_), out.put(xt_sum2_), out.put(xt_max_), out.put(xt_n_), out.put(nav_sum2_), out.put(nav_n_);
  out.put(static_cast<std::uint64_t>(step_xt_.size()));
  for (const CrossTrack& c : step_xt_) out.put(c.sum2), out.put(c.max), out.put(c.n);
  const ThrustStats& ts = thrust_stats_;
  out.put(ts.diff_sum), out.put(ts.diff_sum2), out.put(ts.rate_sum2), out.put(ts.n), out.put(ts.rate_n), out.put(ts.reversals);
  out.put(ts.sign[0]), out.put(ts.sign[1]), out.put(ts.have_last), out.put(ts.last.port_n), out.put(ts.last.stbd_n);
  auto optional = [&](const std::optional<double>& v) { out.put(v.has_value()), out.put(v.value_or(0.0)); };
  optional(min_obstacle_), optional(min_contact_);
  out.put(breaches_);
  out.put(docked_.has_value()), out.put(docked_.value_or(false));
  optional(dock_rel_speed_), optional(miss_distance_);
  // The supervisors' latches (battery.low, nav_degraded and the actuator fault are RunnerState's).
  out.put(battery_empty_reported_), out.put(geofence_reported_), out.put(time_reported_), out.put(was_outside_);
  out.put(nav_bad_since_s_), out.put(nav_hold_), out.put(link_hold_);
  // A simulated plant's velocity and thruster states (the sea keeps them while the computer
  // reboots); zeros with live navigation.
  const drivers::VehicleTruth& tr = sim_.truth();
  out.put_matrix(live_ ? math::Vec3(math::Vec3::Zero()) : tr.nu_water);
  out.put_matrix(live_ ? math::Vec2(math::Vec2::Zero()) : tr.thruster_state_n);
  return s;
}

tasks::RestoreResult MissionRunner::restore_own(const tasks::TaskSnapshot& s) noexcept {
  if (s.version != 1) return tasks::RestoreResult::WrongVersion;
  tasks::StateReader in(s.values);
  constexpr std::int64_t kMax = std::int64_t{1} << 52;
  const double track = in.real(), xt_sum2 = in.real(), xt_max = in.real();
  const auto xt_n = static_cast<std::uint64_t>(in.integer(0, kMax));
  const double nav_sum2 = in.real();
  const auto nav_n = static_cast<std::uint64_t>(in.integer(0, kMax));
  const auto steps = static_cast<std::size_t>(in.integer(0, 1 << 20));
  if (steps != step_xt_.size()) return tasks::RestoreResult::WrongSize;  // another mission
  // Read the per-step figures in a second pass once the rest is known to fit.
  const std::size_t step_values_at = 7;
  for (std::size_t i = 0; i < steps; ++i) in.real(), in.real(), in.integer(0, kMax);
  ThrustStats ts;
  ts.diff_sum = in.real(), ts.diff_sum2 = in.real(), ts.rate_sum2 = in.real();
  ts.n = static_cast<std::uint64_t>(in.integer(0, kMax)), ts.rate_n = static_cast<std::uint64_t>(in.integer(0, kMax));
  ts.reversals = static_cast<int>(in.integer(0, 1 << 30));
  ts.sign[0] = static_cast<int>(in.integer(-1, 1)), ts.sign[1] = static_cast<int>(in.integer(-1, 1));
  ts.have_last = in.flag();
  ts.last.port_n = in.real(), ts.last.stbd_n = in.real();
  auto optional = [&]() -> std::optional<double> {
    const bool has = in.flag();
    const double v = in.real();
    return has ? std::optional<double>(v) : std::nullopt;
  };
  const auto min_obstacle = optional(), min_contact = optional();
  const int breaches = static_cast<int>(in.integer(0, 1 << 30));
  const bool has_docked = in.flag(), docked = in.flag();
  const auto dock_rel_speed = optional(), miss_distance = optional();
  const bool battery_empty = in.flag(), geofence = in.flag(), time_reported = in.flag(), was_outside = in.flag();
  const double nav_bad_since = in.real();
  const bool nav_hold = in.flag(), link_hold = in.flag();
  math::Vec3 nu;
  math::Vec2 thrust;
  in.matrix(nu), in.matrix(thrust);
  if (!std::isfinite(track) || track < 0 || !nu.allFinite() || !thrust.allFinite()) in.reject();
  if (const tasks::RestoreResult r = in.result(); r != tasks::RestoreResult::Ok) return r;
  track_length_ = track, xt_sum2_ = xt_sum2, xt_max_ = xt_max, xt_n_ = xt_n, nav_sum2_ = nav_sum2, nav_n_ = nav_n;
  for (std::size_t i = 0; i < steps; ++i) {
    const std::size_t k = step_values_at + 3 * i;
    step_xt_[i] = {s.values[k], s.values[k + 1], static_cast<std::uint64_t>(s.values[k + 2])};
  }
  thrust_stats_ = ts;
  min_obstacle_ = min_obstacle, min_contact_ = min_contact, breaches_ = breaches;
  docked_ = has_docked ? std::optional<bool>(docked) : std::nullopt;
  dock_rel_speed_ = dock_rel_speed, miss_distance_ = miss_distance;
  battery_empty_reported_ = battery_empty, geofence_reported_ = geofence, time_reported_ = time_reported;
  was_outside_ = was_outside, nav_bad_since_s_ = nav_bad_since, nav_hold_ = nav_hold, link_hold_ = link_hold;
  if (!live_) {
    drivers::VehicleInitialState init;
    init.pos_ned_m = sim_.truth().pos_ned_m;
    init.heading_rad = sim_.truth().heading_rad;
    init.nu_water = nu;
    init.thrust_n = thrust;
    sim_.reset(now_, init);
  }
  return tasks::RestoreResult::Ok;
}

void MissionRunner::refeed_recent_contacts() {
  // No replay with real drivers: without this the picture would stay blank until each vessel
  // reports again. The last report of each that is not yet stale, oldest first, up to a queue.
  const math::Duration stale = std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(contacts_.stale_timeout_s()));
  std::vector<const tasks::ContactReport*> last;
  for (auto it = contact_inputs_.rbegin(); it != contact_inputs_.rend() && last.size() < tasks::ContactTracker::kQueue; ++it) {
    const tasks::ContactReport& r = it->report;
    if (now_ - r.stamp > stale) continue;
    if (std::none_of(last.begin(), last.end(), [&](const tasks::ContactReport* p) { return p->id == r.id; })) last.push_back(&r);
  }
  external_contacts_.clear();
  for (auto it = last.rbegin(); it != last.rend(); ++it) external_contacts_.push_back(**it);
}

std::vector<TaskHealth> MissionRunner::task_health() const {
  std::vector<TaskHealth> out;
  for (const TaskSlot& slot : slots_) {
    TaskHealth h;
    h.name = slot.name;
    static const tasks::TaskHealth kBehaviours{tasks::HealthLevel::Ok, {}, {}};
    const tasks::TaskHealth& health = slot.task != nullptr ? slot.task->health() : kBehaviours;
    const bool running = slot.task != nullptr ? slot.task->running() : std::any_of(behaviours_.begin(), behaviours_.end(), [](const auto& b) { return b != nullptr; });
    h.state = !running ? "stopped" : health.level == tasks::HealthLevel::Fault ? "faulted" : "running";
    h.rate_hz = 1.0 / std::chrono::duration<double>(slot.period).count();
    h.budget_us = std::chrono::duration<double, std::micro>(slot.budget).count();
    const std::size_t n = std::min(slot.samples, slot.exec_us.size());
    if (n > 0) {
      std::array<float, 128> v = slot.exec_us;
      const std::size_t k = std::min(n - 1, static_cast<std::size_t>(0.99 * static_cast<double>(n)));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.begin() + static_cast<std::ptrdiff_t>(n));
      h.exec_us_p99 = v[k];
    }
    h.overruns = slot.overruns;
    h.faults = slot.faults;
    h.reason = health.reason.empty() ? slot.reason : std::string(health.reason);
    out.push_back(std::move(h));
  }
  // The running steps' own tasks (guidance laws, target trackers), run in the guidance slot.
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    if (!behaviours_[i]) continue;
    for (const tasks::SystemTask* t : behaviours_[i]->tasks()) {
      TaskHealth h;
      h.name = mission_.steps[i].id + "." + std::string(t->name());
      const auto& health = t->health();
      h.state = !t->running() ? "stopped" : health.level == tasks::HealthLevel::Fault ? "faulted" : "running";
      h.rate_hz = options_.guidance_rate_hz;
      h.budget_us = std::chrono::duration<double, std::micro>(t->timing().budget).count();
      h.reason = std::string(health.reason);
      out.push_back(std::move(h));
    }
  }
  if (options_.io)
    for (const auto& d : options_.io->health())
      out.push_back({"driver." + d.name, d.state, 0, 0, 0, 0, d.health == "fault" ? 1u : 0u, d.reason});
  return out;
}

LogEntry& MissionRunner::append(std::string_view kind, std::string_view name, std::string_view step) {
  LogEntry& e = log_.emplace_back();
  e.seq = ++seq_;
  e.t_s = t_s_;
  e.kind.assign(kind);
  e.name.assign(name);
  e.step.assign(step);
  return e;
}

void MissionRunner::note(std::string_view kind, std::string_view name, std::string_view step) { append(kind, name, step); }

void MissionRunner::resumed(std::string how) {
  note("resumed", "resumed");
  inputs_.push_back({cycles_, kInputResumed, {}, std::move(how)});
}

std::optional<engine::LabelId> MissionRunner::find_event(std::string_view name) const noexcept {
  const auto it = std::lower_bound(label_index_.begin(), label_index_.end(), name,
                                   [](const auto& entry, std::string_view n) { return entry.first < n; });
  if (it == label_index_.end() || it->first != name) return std::nullopt;
  return it->second;
}

int MissionRunner::step_of(engine::TransitionId t) const {
  return t < mission_.transition_source.size() ? mission_.transition_source[t].step : -1;
}

void MissionRunner::post_now(engine::LabelId event) {
  const bool used = executor_->post(event);
  append(used ? "event" : "ignored", mission_.net.label(event));
}

void MissionRunner::link_input(std::string_view input) {
  using missions::LinkLostPolicy;
  const bool paused = executor_->tokens(mission_.places.paused) > 0;
  if (input == kInputLinkLost) {
    const LinkLostPolicy policy = plan_.on_link_lost;
    const char* what = policy == LinkLostPolicy::Abort  ? "abort"
                       : policy == LinkLostPolicy::Hold ? "hold"
                                                        : "continue";
    print_detail(append("alarm", "link.lost"), "{\"reason\":\"no link traffic for %.0f s\",\"policy\":\"%s\"}",
                 plan_.limits.link_timeout_s.value_or(0.0), what);
    if (policy == LinkLostPolicy::Abort) {
      post_now(std::string_view("link.lost"));  // the supervisor event: preempt to on_abort
    } else if (policy == LinkLostPolicy::Hold && !paused) {
      link_hold_ = post_now(missions::kEventPause);  // keep station until the link returns
    }
  } else if (input == kInputLinkRegained) {
    note("note", "link.regained");
    if (link_hold_) {
      link_hold_ = false;
      if (!nav_hold_) post_now(missions::kEventResume);
    }
  }
}

namespace {

/// An operator input's log detail: who sent it ({} when nobody is named).
void from_detail(LogEntry& e, std::string_view from) {
  DetailWriter d(e.detail);
  if (!from.empty()) d.field("from", from);
  d.finish();
}

}  // namespace

bool MissionRunner::post_now(std::string_view event, std::string_view from) {
  const auto label = find_event(event);
  const bool used = label && executor_->post(*label);
  from_detail(append(used ? "event" : "ignored", event), from);
  return used;
}

void MissionRunner::apply_input(const RecordedInput& in) {
  if (in.name == kInputPlanStored) {
    DetailWriter d(append("operator", "plan.stored").detail);  // nlohmann's order: by key
    if (!in.from.empty()) d.field("from", in.from);
    d.field("plan_id", in.arg);
    d.finish();
  } else if (!in.name.empty() && in.name[0] == '@') {
    link_input(in.name);
  } else {
    post_now(in.name, in.from);
  }
}

void MissionRunner::prepare_behaviours() {
  primitives::BehaviourSetup s;
  s.max_speed_mps = max_speed_mps_;
  s.max_turn_rate_rps = max_turn_rate_rps_;
  s.turn_rate = turn_curve_;
  // A path that ends the mission plans to brake at half what both thrusters give astern at rest
  // (where drag no longer helps): the other half steers, as the corners' deceleration keeps
  // half the drag (tasks/path_follower.cpp); no faster than the speed loop lets its reference
  // fall when braking. DELFIM 0.168, Morvarid 0.5 (0.605 astern), the Otter 0.080 m/s².
  s.stop_decel_mps2 = std::min(vehicle_.thrusters.max_reverse_n / vehicle_.hull.m11_kg, speed_.brake_decel_mps2());
  prepared_.resize(mission_.steps.size());
  behaviours_.assign(mission_.steps.size(), nullptr);
  for (std::size_t i = 0; i < mission_.steps.size(); ++i)
    if (const primitives::PrimitiveKind* kind = mission_.steps[i].plan->kind; kind != nullptr && kind->make_behaviour != nullptr) {
      s.ends_mission = missions::step_ends_mission(mission_, i);
      prepared_[i] = kind->make_behaviour(args_[i], s);
    }
}

void MissionRunner::start_behaviour(std::size_t i, std::optional<std::size_t> resume_segment, bool resumed) noexcept {
  behaviours_[i] = prepared_[i].get();
  if (behaviours_[i] != nullptr)
    behaviours_[i]->start({.now = now_,
                           .nav = nav_,
                           .fallback_pos_ned_m = {plan_.start.north_m, plan_.start.east_m},
                           .resume_segment = resume_segment,
                           .resumed = resumed});
  schedule(i);
}

void MissionRunner::schedule(std::size_t i) {
  behaviour_period_[i] = seconds(1.0 / options_.guidance_rate_hz);
  if (behaviours_[i])
    for (const tasks::SystemTask* t : behaviours_[i]->tasks()) behaviour_period_[i] = std::min(behaviour_period_[i], t->timing().period);
  behaviour_next_[i] = now_;
}

void MissionRunner::action(engine::LabelId action, engine::TransitionId t) {
  const int idx = step_of(t);
  if (idx < 0) return;
  const auto i = static_cast<std::size_t>(idx);
  const TransitionRole role = roles_[t];
  if (role == TransitionRole::Start) {
    start_behaviour(i, std::nullopt, false);
    step_clock_s_[i] = 0;
  } else if (action == action_stop_) {
    behaviours_[i] = nullptr;
  }
}

void MissionRunner::on_fired(engine::TransitionId t, std::uint64_t) noexcept {
  const int idx = step_of(t);
  const std::string& id = mission_.net.transition(t).id;
  append("fired", id, idx >= 0 ? std::string_view(mission_.steps[static_cast<std::size_t>(idx)].id) : std::string_view());
  if (idx < 0) return;
  StepRecord& rec = records_[static_cast<std::size_t>(idx)];
  auto begin = [&] {
    rec.state = StepState::Running;
    if (rec.t_start < 0) rec.t_start = t_s_;
  };
  auto end = [&](StepState state) {
    rec.state = state;
    rec.t_end = t_s_;
  };
  switch (roles_[t]) {
    case TransitionRole::Start:
    case TransitionRole::Begin: begin(); break;
    case TransitionRole::Raise:
    case TransitionRole::Pass: begin(), end(StepState::Done); break;
    case TransitionRole::Finish:
    case TransitionRole::End: end(StepState::Done); break;
    case TransitionRole::Fail:
    case TransitionRole::Timeout: end(StepState::Failed); break;
    case TransitionRole::Preempt: end(StepState::Aborted); break;
    case TransitionRole::None: break;
  }
}

void MissionRunner::on_event_dropped(engine::LabelId e) noexcept {
  append("dropped", mission_.net.label(e));
}

void MissionRunner::sense_and_estimate() {
  const math::Time now = now_;
  if (live_) {
    struct Filters final : NavSink {
      tasks::EkfNavigationTask& ekf;
      tasks::ComplementaryNavigationTask& cf;
      tasks::FadingFilterTask& fkf;
      MissionRunner& runner;
      Filters(tasks::EkfNavigationTask& e, tasks::ComplementaryNavigationTask& c, tasks::FadingFilterTask& f, MissionRunner& r)
          : ekf(e), cf(c), fkf(f), runner(r) {}
      void push(const math::GpsFix& s) noexcept override { ekf.push(s), cf.push(s); }
      void push(const math::HeadingSample& s) noexcept override { ekf.push(s), cf.push(s), fkf.push(s); }
      void push(const math::DopplerSample& s) noexcept override { ekf.push(s), cf.push(s), fkf.push(s); }
      void push(const math::ImuSample& s) noexcept override { ekf.push(s), cf.push(s); }
      void push(const tasks::ContactReport& c) noexcept override { runner.contacts_.push(c); }
    } filters(ekf_, cf_, fkf_, *this);
    options_.io->sense(now, filters);
  } else {
    sensors_.sample(sim_.truth());
  }
  math::GpsFix g;
  math::HeadingSample h;
  math::ImuSample m;
  math::DopplerSample d;
  while (sensors_.pop_gps(now, g)) {
    // A scripted outage (SimOptions::gps_outages) loses the fixes measured inside it.
    // On the plan's timeline (from the start): none while the start waits for navigation.
    const double t = std::chrono::duration<double>(g.stamp.time_since_epoch()).count() - start_wait_s_;
    if (gating()) {
      ekf_.push(g), cf_.push(g);
      continue;
    }
    while (outage_next_ < options_.gps_outages.size() && options_.gps_outages[outage_next_].second <= t) ++outage_next_;
    if (outage_next_ < options_.gps_outages.size() && options_.gps_outages[outage_next_].first <= t) continue;
    ekf_.push(g), cf_.push(g);
  }
  while (sensors_.pop_heading(now, h)) ekf_.push(h), cf_.push(h), fkf_.push(h);
  while (sensors_.pop_imu(now, m)) ekf_.push(m), cf_.push(m);
  while (sensors_.pop_doppler(now, d)) ekf_.push(d), cf_.push(d), fkf_.push(d);
  run_task(slots_[0], [&] { ekf_.update(now, slots_[0].period); });
  run_task(slots_[1], [&] { cf_.update(now, slots_[1].period); });
  run_task(slots_[kFadingSlot], [&] { fkf_.update(now, slots_[kFadingSlot].period); });
  // The EKF (REFERENCE.md §2.2 with current states) gives everything by default. With
  // "navigation": "complementary" the DELFIM filter (§1.1) gives position and current and the
  // 6-state EKF heading, rates and water velocity (docs/validation.md compares the two).
  nav_ = ekf_.nav_state();
  const math::NavState& cf = cf_.nav_state();
  if (vehicle_.navigation == drivers::NavigationKind::Complementary && nav_.valid && cf.valid) {
    nav_.pos_ned_m = cf.pos_ned_m;
    nav_.current_valid = cf.current_valid;
    nav_.current_ned_mps = cf.current_ned_mps;
    nav_.current_sigma_mps = cf.current_sigma_mps;
  }
  track_contacts();
}

void MissionRunner::push_contact(const tasks::ContactReport& report) {
  if (external_contacts_.size() >= tasks::ContactTracker::kQueue) return;
  external_contacts_.push_back(report);
  contact_inputs_.push_back({cycles_, report});
}

void MissionRunner::track_contacts() {
  tasks::ContactReport r;
  // The plan's vessels move on its timeline: not seen before the start (the gate's wait), so
  // that the tracker meets them as it would have without one.
  for (auto& c : sim_contacts_)
    if (!gating() && c.report(plan_t_s(), now_, r)) contacts_.push(r);
  for (const auto& e : external_contacts_) contacts_.push(e);
  external_contacts_.clear();
  TaskSlot& slot = slots_[kContactsSlot];
  if (now_ < slot.next) return;
  run_task(slot, [&] {
    contacts_.set_own(nav_);
    contacts_.update(now_, slot.period);
  });
  std::size_t n = 0;
  const std::uint32_t closing = excluded_contact_;
  for (std::size_t i = 0; i < tasks::ContactTracker::kMaxContacts; ++i) {
    const tasks::ContactTrack& t = contacts_.tracks()[i];
    if (!contacts_.used(i) || !t.has_state) continue;
    ContactView& v = snap_.contacts[n++];
    v.id = t.id;
    v.name = t.name;
    v.pos_ned_m = t.pos_ned_m;
    v.cog_rad = t.cog_rad();
    v.sog_mps = t.sog_mps();
    v.length_m = std::isfinite(t.length_m) ? t.length_m : 0.0;
    v.cpa_m = t.cpa_m;
    v.tcpa_s = t.tcpa_s;
    v.range_m = t.range_m;
    v.age_s = math::to_seconds(now_ - t.last_report);
    v.target = t.id == closing;
    v.warning = !v.target && std::isfinite(t.cpa_m) && t.tcpa_s >= 0.0 && t.cpa_m - 0.5 * v.length_m < safety_distance_m_;
  }
  snap_.contact_count = n;
  if (!finished_) log_contacts();
}

void MissionRunner::log_contacts() {
  // The run log carries the picture: each track when it appears and when it goes stale, and
  // every 10 s of mission time all of them (id, name, position, COG, SOG, CPA, TCPA).
  // Members in nlohmann::json's order (by key), as these entries were written with it.
  const auto view_json = [](DetailWriter& d, const ContactView& v) {
    d.field("cog_deg", std::round(math::rad_to_deg(v.cog_rad < 0 ? v.cog_rad + 2 * math::kPi : v.cog_rad) * 10) / 10);
    if (std::isfinite(v.cpa_m)) d.field("cpa_m", std::round(v.cpa_m * 10) / 10);
    else d.null_field("cpa_m");
    d.field("e", std::round(v.pos_ned_m.y() * 10) / 10);
    d.field("id", v.id);
    d.field("n", std::round(v.pos_ned_m.x() * 10) / 10);
    if (v.name[0] != '\0') d.field("name", v.name.data());
    d.field("sog_mps", std::round(v.sog_mps * 100) / 100);
    d.field("tcpa_s", std::round(v.tcpa_s * 10) / 10);
  };
  std::array<std::uint32_t, tasks::ContactTracker::kMaxContacts> now_ids{};
  for (std::size_t i = 0; i < snap_.contact_count; ++i) {
    const ContactView& v = snap_.contacts[i];
    now_ids[i] = v.id;
    if (std::find(logged_ids_.begin(), logged_ids_.end(), v.id) == logged_ids_.end()) {
      DetailWriter d(append("note", "contact.new", current_step_id()).detail);
      view_json(d, v);
      d.finish();
    }
  }
  for (const std::uint32_t id : logged_ids_)
    if (id != 0 && std::find(now_ids.begin(), now_ids.end(), id) == now_ids.end()) {
      DetailWriter d(append("note", "contact.lost", current_step_id()).detail);
      d.field("id", id);
      d.finish();
    }
  logged_ids_ = now_ids;
  if (snap_.contact_count > 0 && t_s_ >= next_contacts_log_s_) {
    next_contacts_log_s_ = t_s_ + 10.0;
    DetailWriter d(append("note", "contacts", current_step_id()).detail);
    d.begin_array("contacts");
    for (std::size_t i = 0; i < snap_.contact_count; ++i) {
      d.begin_object();
      view_json(d, snap_.contacts[i]);
      d.end_object();
    }
    d.end_array();
    d.finish();
  }
}

const std::string& MissionRunner::current_step_id() const noexcept {
  return current_ < mission_.steps.size() ? mission_.steps[current_].id : kNoStep;
}

math::Vec2 MissionRunner::position() const noexcept {
  if (!live_) return sim_.truth().pos_ned_m;
  return nav_.valid ? nav_.pos_ned_m : last_pos_;
}

math::Vec2 MissionRunner::est_position() const noexcept { return nav_.valid ? nav_.pos_ned_m : position(); }

void MissionRunner::supervise() {
  if (options_.io) {
    options_.io->poll_events(io_events_);
    log_driver_health();
  }
  if (fence_.size() >= 3) {
    // Onboard the supervisor sees the estimate; the report counts true breaches.
    const math::Vec2 est = est_position();
    const bool inside = missions::point_in_polygon({est.x(), est.y()}, fence_);
    if (!geofence_reported_ && !inside) {
      geofence_reported_ = true;
      if (ev_geofence_) pending_.push_back(*ev_geofence_);
    } else if (geofence_reported_ && inside && missions::polygon_distance_m({est.x(), est.y()}, fence_) >= kGeofenceRearm_m) {
      // Re-armed with hysteresis: back inside by a margin, so noise on the line cannot
      // raise a breach every period.
      geofence_reported_ = false;
      note("note", "geofence.rearmed");
    }
    const math::Vec2 tru = position();
    const bool outside = !missions::point_in_polygon({tru.x(), tru.y()}, fence_);
    if (outside && !was_outside_) ++breaches_;
    was_outside_ = outside;
  }
  if (plan_.limits.max_duration_s && !time_reported_ && plan_t_s() > *plan_.limits.max_duration_s) {
    time_reported_ = true;
    if (ev_time_exceeded_) pending_.push_back(*ev_time_exceeded_);
  }
  supervise_battery();
  if (!gating()) supervise_navigation();  // while the start waits, the gate judges navigation
}

void MissionRunner::log_driver_health() {
  // Each change of a navigation driver's judged health, named with its figure; allocates only
  // when there is one.
  DriverHealthChange c;
  while (options_.io->poll_health_change(c)) {
    const drivers::NavHealth& h = c.health;
    const bool ok = h.reason == drivers::NavHealthReason::None || h.reason == drivers::NavHealthReason::Link;
    DetailWriter d(append(ok ? "note" : "alarm", ok ? "driver.recovered" : "driver.degraded").detail);
    d.field("age_s", std::round(h.age_s * 10.0) / 10.0);  // nlohmann::json's order: by key
    if (!ok) d.field("cause", drivers::nav_health_reason_name(h.reason));
    d.field("checksum_failure_pct", std::round(h.checksum_fraction * 1000.0) / 10.0);
    d.field("checksum_failures", h.window_checksum_failures);
    d.field("driver", c.driver.data());
    d.field("garbage_pct", std::round(h.garbage_fraction * 1000.0) / 10.0);
    d.field("position_source", h.position);
    if (!ok) {
      char reason[sizeof c.driver + sizeof h.message + 2];
      std::snprintf(reason, sizeof reason, "%s: %s", c.driver.data(), h.message.data());
      d.field("reason", reason);
    }
    d.field("sentences", h.window_sentences);
    d.field("stale_after_s", std::round(h.stale_after_s * 10.0) / 10.0);
    d.field("window_s", std::round(h.window_span_s * 10.0) / 10.0);
    d.finish();
  }
}

void MissionRunner::supervise_navigation() {
  const double sigma = nav_.valid ? std::max(nav_.pos_sigma_m.x(), nav_.pos_sigma_m.y()) : std::numeric_limits<double>::infinity();
  const double timeout = plan_.limits.nav_timeout_s.value_or(missions::kDefaultNavTimeout_s);
  const bool paused = executor_->tokens(mission_.places.paused) > 0;
  // Degraded position drivers count as a lost estimate: the filter would coast on fixes that
  // cannot be trusted (or on none) while its σ still looks fine.
  const bool source_ok = !options_.io || options_.io->position_source_ok();
  if (!(sigma > vehicle_.max_position_sigma_m) && source_ok) {
    nav_bad_since_s_ = -1;
    if (nav_degraded_) {
      nav_degraded_ = false;
      print_detail(append("note", "navigation.recovered"), "{\"position_sigma_m\":%.2f}", sigma);
      if (nav_hold_) {
        nav_hold_ = false;
        if (!link_hold_) post_now(missions::kEventResume);
      }
    }
    return;
  }
  if (nav_bad_since_s_ < 0) nav_bad_since_s_ = t_s_;
  if (nav_degraded_ || t_s_ - nav_bad_since_s_ < timeout) return;
  nav_degraded_ = true;
  const bool hold = plan_.on_nav_degraded == missions::NavDegradedPolicy::Hold;
  char sigma_text[32] = "null";  // no valid estimate at all
  if (std::isfinite(sigma)) std::snprintf(sigma_text, sizeof sigma_text, "%.2f", sigma);
  char reason[96];
  if (!source_ok && !(sigma > vehicle_.max_position_sigma_m))
    std::snprintf(reason, sizeof reason, "position drivers degraded for %.0f s", timeout);
  else
    std::snprintf(reason, sizeof reason, "position 1 sigma above %.1f m for %.0f s", vehicle_.max_position_sigma_m, timeout);
  print_detail(append("alarm", "navigation.degraded"),
               "{\"reason\":\"%s\",\"position_sigma_m\":%s,\"position_source_ok\":%s,\"policy\":\"%s\"}", reason,
               sigma_text, source_ok ? "true" : "false", hold ? "hold" : "abort");
  if (!hold) {
    if (ev_nav_degraded_) pending_.push_back(*ev_nav_degraded_);  // preempt to on_abort, on dead reckoning
  } else if (!paused) {
    nav_hold_ = post_now(missions::kEventPause);  // keep station on dead reckoning
  }
}
void MissionRunner::supervise_battery() {
  if (!battery_.present()) return;
  constexpr double kWh = math::kJoulesPerWattHour;
  if (battery_.low() && !battery_low_reported_) {
    battery_low_reported_ = true;
    print_detail(append("alarm", "battery.low"),
                 "{\"reason\":\"what is left no longer brings the vehicle home with the reserve\",\"remaining_wh\":%.1f,"
                 "\"home_wh\":%.1f,\"reserve_wh\":%.1f}",
                 battery_.remaining_j() / kWh, battery_.return_need_j() / kWh, battery_.reserve_j() / kWh);
    if (ev_battery_low_) pending_.push_back(*ev_battery_low_);  // the supervisor event: preempt to on_abort
  }
  if (battery_.health().level == tasks::HealthLevel::Fault && !battery_empty_reported_) {
    battery_empty_reported_ = true;
    append("alarm", "battery.empty").detail = "{\"reason\":\"the battery is flat: no thrust\"}";
  }
}

void MissionRunner::guide() {
  const bool paused = executor_->tokens(mission_.places.paused) > 0;
  snap_.cross_track_m = 0;
  was_on_leg_ = on_leg_;
  on_leg_ = false;
  cruising_ = false;
  if (!restart_.empty() && nav_.valid) {  // after a restore: the running steps' behaviours
    for (const auto& [i, segment] : restart_) {
      start_behaviour(i, segment, true);
      if (behaviours_[i]) {
        const std::string prefix = records_[i].id + "/";
        for (tasks::SystemTask* t : behaviours_[i]->tasks())
          for (const auto& [name, snap] : restart_tasks_)
            if (name.size() == prefix.size() + t->name().size() && name.starts_with(prefix) && name.ends_with(t->name())) {
              // Started here (behaviours start their tasks at their first update, and leave a
              // running one as it is) so that the first update already has the restored state.
              if (!t->running()) t->start(now_);
              restore_task(*t, name, snap);
            }
      }
    }
    restart_.clear();
    restart_tasks_.clear();
  }
  const math::Vec2 truth = position();
  for (auto& target : targets_)
    if (target.scripted) target.scripted->set_time(plan_t_s(), truth);
  if (!paused)
    for (std::size_t i = 0; i < behaviours_.size(); ++i) {
      if (!behaviours_[i]) continue;
      step_clock_s_[i] += dt_s_;
      const auto& timeout = mission_.steps[i].plan->timeout_s;
      if (timeout && step_clock_s_[i] > *timeout && step_clock_s_[i] - dt_s_ <= *timeout && step_events_[i].timeout)
        pending_.push_back(*step_events_[i].timeout);
    }
  // The behaviours at the guidance period. While paused, timers are frozen and the vehicle
  // holds station (control_actuate).
  run_task(slots_[5], [&] {
    if (paused) return;
    tasks::GuidanceCommand motion{}, other{};
    motion.stamp = other.stamp = now_;
    motion.mode = tasks::GuidanceCommand::Mode::Stop;
    other.mode = tasks::GuidanceCommand::Mode::Idle;
    bool have_motion = false;
    snap_.dock_stage = 0;
    current_ = SIZE_MAX;
    current_progress_ = 0;
    for (std::size_t i = 0; i < behaviours_.size(); ++i) {
      primitives::Behaviour* b = behaviours_[i];
      if (b == nullptr) continue;
      if (now_ < behaviour_next_[i]) {  // between its own periods: its last command stands
        if (b->motion()) motion = last_command_[i], have_motion = true, current_ = i, current_progress_ = b->progress();
        else if (other.mode == tasks::GuidanceCommand::Mode::Idle) other = last_command_[i];
        continue;
      }
      behaviour_next_[i] += behaviour_period_[i];
      if (behaviour_next_[i] <= now_) behaviour_next_[i] = now_ + behaviour_period_[i];
      const double dt = std::chrono::duration<double>(behaviour_period_[i]).count();
      tasks::GuidanceCommand out{};
      out.stamp = now_;
      const auto status = b->update({now_, dt, step_clock_s_[i], &nav_}, out);
      last_command_[i] = out;
      if (b->motion()) {
        motion = out;
        have_motion = true;
        current_ = i;
        current_progress_ = b->progress();
        snap_.dock_stage = b->dock_stage();
      } else {
        if (other.mode == tasks::GuidanceCommand::Mode::Idle) other = out;
        if (current_ == SIZE_MAX) current_ = i;
      }
      if (status == primitives::Behaviour::Status::Done) {
        if (math::Vec2 tp, tv; b->dock_stage() > 0 && target_truth(i, tp, tv)) {
          docked_ = true;
          dock_rel_speed_ = (sim_.truth().vel_ned_mps - tv).norm();
        }
        if (step_events_[i].done) pending_.push_back(*step_events_[i].done);
      } else if (status == primitives::Behaviour::Status::Failed) {
        if (!b->failure().empty()) note("alarm", b->failure(), mission_.steps[i].id);
        if (step_events_[i].failed) pending_.push_back(*step_events_[i].failed);
      }
    }
    // A motion step steers; else a step that keeps station beside the net (wait) does.
    guidance_ = have_motion || other.mode == tasks::GuidanceCommand::Mode::Idle ? motion : other;
  });
  update_excluded_contact();
  if (!paused) avoid(current_);
  // Scoring on the true position, every period.
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    const primitives::Behaviour* b = behaviours_[i];
    if (b == nullptr || !b->motion()) continue;
    if (auto xt = b->cross_track_at(truth)) {
      on_leg_ = !paused;
      const std::size_t segment = b->path_segment().value_or(SIZE_MAX);
      if (!was_on_leg_ || segment != leg_segment_) leg_start_s_ = t_s_, leg_segment_ = segment;
      const double surge = live_ ? nav_.vel_water_body_mps.x() : sim_.truth().nu_water.x();
      cruising_ = on_leg_ && t_s_ - leg_start_s_ >= kCaptureTime_s && surge >= kCruiseSpeed_mps;
      snap_.cross_track_m = *xt;
      xt_sum2_ += *xt * *xt;
      xt_max_ = std::max(xt_max_, std::abs(*xt));
      ++xt_n_;
      CrossTrack& sx = step_xt_[i];
      sx.sum2 += *xt * *xt;
      sx.max = std::max(sx.max, std::abs(*xt));
      ++sx.n;
    }
    if (math::Vec2 tp, tv; b->dock_stage() == 0 && target_truth(i, tp, tv))
      miss_distance_ = std::min(miss_distance_.value_or(1e18), (tp - truth).norm());
  }
  snap_.paused = paused;
  if (current_ < behaviours_.size() && behaviours_[current_]) snap_.step.assign(mission_.steps[current_].id);  // reserved
  else snap_.step.clear();
  snap_.step_progress = current_progress_;
  snap_.step_eta_s = -1;
  if (current_ < behaviours_.size() && behaviours_[current_]) {
    const missions::PlanStep& step = *mission_.steps[current_].plan;
    const double elapsed = step_clock_s_[current_];
    const double d = step.number("duration_s", -1);
    if (current_progress_ > 0.02)
      snap_.step_eta_s = elapsed * (1 - current_progress_) / current_progress_;  // at the pace so far
    else if (d > 0)
      snap_.step_eta_s = std::max(0.0, d - elapsed);  // timed steps: wait, hold, station keep
    if (d > 0 && current_progress_ <= 0) {
      snap_.step_progress = std::clamp(elapsed / d, 0.0, 1.0);
      snap_.step_eta_s = std::max(0.0, d - elapsed);
    }
  }
}

void MissionRunner::avoid(std::size_t step) {
  if (!nav_.valid) return;
  using Mode = tasks::GuidanceCommand::Mode;
  if (guidance_.mode != Mode::Setpoint && guidance_.mode != Mode::Thrust) return;  // nothing steers
  const std::string& step_id = step < mission_.steps.size() ? mission_.steps[step].id : kNoStep;
  // The vessels first (COLREGs), then the charted hazards: a course the rules choose must still
  // go round an obstacle.
  if (contacts_.count() > 0 || colregs_active_) {
    TaskSlot& cs = slots_[kColregsSlot];
    run_task(cs, [&] {
      colregs_.set_nav(nav_);
      colregs_.set_contacts(&contacts_);
      colregs_.set_excluded(excluded_contact_);  // the docking target is not avoided (nor the one to intercept)
      colregs_.set_command(guidance_);
      colregs_.update(now_, cs.period);
    });
    for (const tasks::EncounterRecord& e : colregs_.encounters()) {
      if (e.id == 0 || !e.acted || math::to_seconds(e.action_time.time_since_epoch()) < t_s_ - 1e-9) continue;
      DetailWriter d(append("note", "colregs.action", step_id).detail);  // nlohmann::json's order: by key
      d.field("action_deg", std::round(math::rad_to_deg(e.first_action_rad) * 10) / 10);
      d.field("contact", e.id);
      if (const tasks::ContactTrack* t = contacts_.find(e.id); t != nullptr && t->name[0] != '\0') d.field("name", t->name.data());
      d.field("range_m", std::round(e.range_at_action_m * 10) / 10);
      d.field("situation", tasks::encounter_name(e.situation));
      d.field("tcpa_s", std::round(e.tcpa_at_action_s * 10) / 10);
      d.finish();
    }
    if (colregs_.active() != colregs_active_) {
      colregs_active_ = colregs_.active();
      if (!colregs_active_) note("note", "colregs.clear", step_id);
    }
    if (colregs_active_) guidance_ = colregs_.command();
  }
  if (obstacles_.empty()) return;
  TaskSlot& slot = slots_[kAvoidSlot];
  run_task(slot, [&] {  // the obstacles' places and the path ahead only when the task is due
    for (std::size_t k = 0; k < obstacles_.size(); ++k) {
      const missions::PlanObstacle& ob = plan_.obstacles[k];
      obstacles_[k].vel_ned_mps = {ob.vel_north_mps, ob.vel_east_mps};
      obstacles_[k].centre_ned_m = math::Vec2(ob.center.ned.north_m, ob.center.ned.east_m) + plan_t_s() * obstacles_[k].vel_ned_mps;
    }
    std::array<math::Vec2, tasks::ObstacleAvoidance::kMaxPathPoints> ahead;
    std::size_t n = 0;
    if (step < behaviours_.size() && behaviours_[step] && behaviours_[step]->motion())
      n = behaviours_[step]->path_ahead(avoid_horizon_m_, ahead);
    avoid_.set_nav(nav_);
    avoid_.set_obstacles(obstacles_.data(), obstacles_.size());
    avoid_.set_path_ahead(ahead.data(), n);
    avoid_.set_command(guidance_);
    avoid_.update(now_, slot.period);
  });
  const std::string& id = step_id;
  if (avoid_.engaged() != avoiding_) {
    avoiding_ = avoid_.engaged();
    note("note", avoiding_ ? "avoid.detour" : "avoid.clear", id);
  }
  if (avoid_.emergency() && !emergency_) note("alarm", "avoid.emergency_stop", id);
  emergency_ = avoid_.emergency();
  if (avoid_.active()) guidance_ = avoid_.command();
}

void MissionRunner::control_actuate(const tasks::GuidanceCommand& demand) {
  const bool paused = !finished_ && executor_->tokens(mission_.places.paused) > 0;
  tasks::GuidanceCommand g = demand;
  if (paused || (finished_ && !released_) || (waiting_for_nav_ && nav_.valid)) {
    // Keep station where the pause began, the mission ended or the start waits for navigation
    // (from its first valid estimate), in two states. Braking: come to rest on the present
    // heading, to the speed through the water that stems the current along the bow (station
    // keeping's drift inside its circle would coast: Morvarid 7 m from 1.5 m/s, beyond the 5 m
    // watch circle, docs/validation.md). Anchored, once at rest over the ground along the bow
    // (across it a current may set it): the StationKeeping task holds the station — where the
    // pause or the end found the vehicle, unless braking carried it out of the watch circle:
    // then where it came to rest, rather than turn back to a point it ran past.
    if (!hold_point_) {
      hold_point_ = est_position();
      hold_anchored_ = false;
      hold_.stop(now_);
    }
    if (waiting_for_nav_ && !(nav_.pos_sigma_m.maxCoeff() <= options_.start_position_sigma_m)) {
      // The start waits: until the position is known, the station is where the estimate says
      // the vehicle is (it would otherwise drive to where the first fix put it).
      hold_point_ = est_position();
      if (hold_anchored_) hold_.set_point(*hold_point_);
    }
    const math::Vec2 bow{std::cos(nav_.heading_rad), std::sin(nav_.heading_rad)};
    if (!hold_anchored_ && nav_.valid && nav_.vel_ned_mps.dot(bow) <= kRestSpeed_mps) {
      hold_anchored_ = true;
      if ((est_position() - *hold_point_).norm() > options_.hold_radius_m) hold_point_ = est_position();
      hold_.set_point(*hold_point_);
      hold_.start(now_);
      slots_[6].next = now_;
    }
    g = {};
    if (hold_anchored_) {
      run_task(slots_[6], [&] {
        // While the start waits, the current only once its estimate is trusted (a converging
        // estimate would turn the bow, in still water too).
        math::NavState n = nav_;
        if (waiting_for_nav_ && !(n.current_sigma_mps.maxCoeff() <= kTrustedCurrentSigma_mps)) n.current_valid = false;
        hold_.set_nav(n);
        hold_.update(now_, slots_[6].period);
      });
      g = hold_.command();
    } else if (nav_.valid) {
      g.mode = tasks::GuidanceCommand::Mode::Setpoint;
      g.heading_rad = nav_.heading_rad;
      g.speed_mps = nav_.current_valid ? -nav_.current_ned_mps.dot(bow) : 0.0;
      g.brake = true;
    }
  } else {
    if (hold_point_) {
      hold_point_.reset();
      hold_.stop(now_);
    }
    if (released_ || waiting_for_nav_) {  // nothing to hold on before a first estimate
      g = {};
      g.mode = tasks::GuidanceCommand::Mode::Stop;
    }
  }
  g.stamp = now_;
  snap_.heading_cmd_rad = g.heading_rad;
  heading_.set_nav(nav_);
  heading_.set_command(g);
  run_task(slots_[2], [&] { heading_.update(now_, slots_[2].period); });
  speed_.set_nav(nav_);
  speed_.set_command(g);
  run_task(slots_[3], [&] { speed_.update(now_, slots_[3].period); });
  allocation_.set_demand(g, {g.stamp, speed_.wrench().surge_n, heading_.wrench().yaw_nm});
  run_task(slots_[4], [&] { allocation_.update(now_, slots_[4].period); });
  command_ = allocation_.command();
  command_.stamp = now_;
  if (!finished_) account_thrust();
  math::ThrusterCommand applied = command_;
  if (options_.io) {
    // The drivers carry the command; what the actuators report applied is what moves the
    // simulated plant (when there is one) and what the EKF's model takes.
    applied = options_.io->actuate(command_, now_);
    ekf_.push(applied);
    fkf_.push(applied);
    if (!live_) sim_.step(applied, dt_);
  } else {
    if (battery_empty_reported_) applied.port_n = applied.stbd_n = 0.0;  // a flat battery drives nothing
    while (!gating() && fault_next_ < options_.thruster_faults.size() && options_.thruster_faults[fault_next_].t_s <= plan_t_s()) {
      const auto& f = options_.thruster_faults[fault_next_++];
      sim_.set_thruster_effectiveness(f.port, f.stbd);
    }
    ekf_.push(applied);
    fkf_.push(applied);
    sim_.step(applied, dt_);
  }
  // The energy of what the thrusters applied, at the hull's speed through the water.
  battery_.set_load(applied.port_n, applied.stbd_n, live_ ? nav_.vel_water_body_mps.x() : sim_.truth().nu_water.x());
  battery_.set_nav(nav_);
  run_task(slots_[kBatterySlot], [&] { battery_.update(now_, slots_[kBatterySlot].period); });
  now_ += dt_;
}

void MissionRunner::account_thrust() noexcept {
  ThrustStats& s = thrust_stats_;
  if (!cruising_) {
    s.have_last = false;  // rates only between consecutive leg samples
    return;
  }
  const double diff = command_.port_n - command_.stbd_n;
  s.diff_sum += diff;
  s.diff_sum2 += diff * diff;
  ++s.n;
  if (s.have_last) {
    const double dp = (command_.port_n - s.last.port_n) / dt_s_, ds = (command_.stbd_n - s.last.stbd_n) / dt_s_;
    s.rate_sum2 += 0.5 * (dp * dp + ds * ds);
    ++s.rate_n;
  }
  s.last = command_;
  s.have_last = true;
  const double eps = 0.01 * vehicle_.thrusters.max_forward_n;
  const double t[2] = {command_.port_n, command_.stbd_n};
  for (int i = 0; i < 2; ++i) {
    const int sign = t[i] > eps ? 1 : t[i] < -eps ? -1 : 0;
    if (sign == 0) continue;
    if (s.sign[static_cast<std::size_t>(i)] != 0 && sign != s.sign[static_cast<std::size_t>(i)]) ++s.reversals;
    s.sign[static_cast<std::size_t>(i)] = sign;
  }
}

void MissionRunner::account() {
  const auto& tr = sim_.truth();
  const math::Vec2 pos = position();
  snap_.t_s = t_s_;
  constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  snap_.true_pos = live_ ? math::Vec2(kUnknown, kUnknown) : pos;
  snap_.true_heading_rad = live_ ? kUnknown : tr.heading_rad;
  snap_.est_pos = est_position();
  snap_.est_heading_rad = nav_.heading_rad;
  snap_.speed_mps = live_ ? nav_.vel_ned_mps.norm() : tr.vel_ned_mps.norm();
  snap_.est_speed_mps = nav_.vel_ned_mps.norm();
  snap_.cmd_port_n = command_.port_n;
  snap_.cmd_stbd_n = command_.stbd_n;
  snap_.holding = holding();
  snap_.waiting_for_navigation = waiting_for_nav_;
  snap_.cruising = cruising_;
  if (battery_.present()) {
    constexpr double kWh = math::kJoulesPerWattHour;
    snap_.battery_soc = battery_.state_of_charge();
    snap_.battery_remaining_wh = battery_.remaining_j() / kWh;
    snap_.battery_needed_wh = (battery_.return_need_j() + battery_.reserve_j()) / kWh;
    const double endurance = battery_.endurance_s();
    snap_.battery_endurance_s = endurance >= 0 ? endurance : std::numeric_limits<double>::quiet_NaN();
  }
  if (finished_) return;
  if (!waiting_for_nav_) track_length_ += (pos - last_pos_).norm();  // the mission's (its progress)
  last_pos_ = pos;
  if (nav_.valid && !live_) {
    nav_sum2_ += (nav_.pos_ned_m - pos).squaredNorm();
    ++nav_n_;
  }
  for (const auto& ob : plan_.obstacles) {
    const double t = plan_t_s();
    const math::Vec2 c(ob.center.ned.north_m + ob.vel_north_mps * t, ob.center.ned.east_m + ob.vel_east_mps * t);
    const double d = (pos - c).norm() - ob.radius_m;
    min_obstacle_ = std::min(min_obstacle_.value_or(1e18), d);
  }
  const std::uint32_t closing = excluded_contact_;
  for (std::size_t k = 0; k < sim_contacts_.size(); ++k) {
    if (sim_contacts_[k].id() == closing) continue;  // the vessel a step docks with or intercepts
    math::Vec2 cp, cv;
    sim_contacts_[k].truth(plan_t_s(), cp, cv);
    const double d = (pos - cp).norm() - 0.5 * sim_contacts_[k].plan().length_m;
    if (d < contact_min_[k].first) contact_min_[k] = {d, t_s_};
    min_contact_ = std::min(min_contact_.value_or(1e18), d);
  }
  if (last_track_t_ < 0 || t_s_ - last_track_t_ >= track_period_s_) {
    if (true_track_.size() == kTrackCapacity) {  // keep every other point, sample at half the rate
      const auto halve = [](auto& v) {
        for (std::size_t i = 0; 2 * i < v.size(); ++i) v[i] = v[2 * i];
        v.resize((v.size() + 1) / 2);
      };
      halve(true_track_), halve(est_track_), halve(trace_);
      track_period_s_ *= 2.0;
    }
    last_track_t_ = t_s_;
    true_track_.push_back(pos);
    est_track_.push_back(nav_.valid ? nav_.pos_ned_m : pos);
    trace_.push_back({.t_s = t_s_,
                      .cmd_port_n = command_.port_n,
                      .cmd_stbd_n = command_.stbd_n,
                      .cross_track_m = on_leg_ ? snap_.cross_track_m : std::numeric_limits<double>::quiet_NaN(),
                      .true_heading_rad = snap_.true_heading_rad,
                      .est_heading_rad = nav_.heading_rad});
  }
  const double p = std::clamp(track_length_ / planned_length_m_, 0.0, 0.99);
  snap_.progress = p;
  const double elapsed = plan_t_s();
  snap_.eta_s = p > 0.05 ? elapsed * (1 - p) / p : std::max(0.0, planned_duration_s_ - elapsed);
}

void MissionRunner::end_run(bool time_limited) {
  finished_ = true;
  time_limited_ = time_limited;
  end_pos_ = position();
  end_t_s_ = t_s_;
  for (auto& r : records_)
    if (r.state == StepState::Pending) r.state = StepState::Skipped;
  if (time_limited) {
    // The running steps, comma-separated, as far as the entry's step field holds them.
    char running[kLogStepSize] = {};
    std::size_t n = 0;
    bool cut = false;
    for (std::size_t i = 0; i < behaviours_.size(); ++i) {
      if (!behaviours_[i]) continue;
      const std::string& id = mission_.steps[i].id;
      const std::size_t need = id.size() + (n > 0 ? 1 : 0);
      if (n + need >= sizeof running) {
        cut = true;
        break;
      }
      if (n > 0) running[n++] = ',';
      id.copy(running + n, id.size());
      n += id.size();
    }
    LogEntry& e = append("alarm", "mission.time_limit", {running, n});
    if (cut) e.step.assign(std::string_view(running, sizeof running));  // cut visibly ("...")
    print_detail(e, "{\"reason\":\"the simulation's time limit of %.0f s of mission time was reached\",\"limit_s\":%.1f}",
                 time_limit_s_, time_limit_s_);
  }
}

bool MissionRunner::start_gate() {
  if (options_.start_now) return true;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double pos = nav_.valid ? nav_.pos_sigma_m.maxCoeff() : kInf;
  // Infinite for a filter without current states: the position alone is gated.
  const double cur = nav_.valid ? nav_.current_sigma_mps.maxCoeff() : kInf;
  const bool source_ok = !options_.io || options_.io->position_source_ok();
  const bool ready = nav_.valid && source_ok && pos <= options_.start_position_sigma_m &&
                     (!std::isfinite(cur) || cur <= options_.start_current_sigma_mps);
  const double waited = t_s_;  // from the run's first cycle (after a restore, counted on)
  const auto sigmas = [&](DetailWriter& d) { nav_sigma_fields(d, nav_); };
  if (ready) {
    DetailWriter d(append("note", "nav.ready").detail);
    sigmas(d);
    d.field("waited_s", std::round(waited * 100.0) / 100.0);
    d.finish();
    waiting_for_nav_ = false;
    return true;
  }
  if (waited >= options_.start_timeout_s) {
    // The policy: start anyway (an operator who started it is there to abort), loudly.
    DetailWriter d(append("alarm", "nav.not_ready").detail);
    sigmas(d);
    d.field("position_source_ok", source_ok);
    d.field("reason", "navigation not ready at the start gate's timeout: the mission starts anyway");
    d.field("valid", nav_.valid);
    d.field("waited_s", std::round(waited * 100.0) / 100.0);
    d.finish();
    waiting_for_nav_ = false;
    return true;
  }
  if (!waiting_for_nav_) {
    waiting_for_nav_ = true;
    DetailWriter d(append("note", "nav.waiting").detail);
    d.field("current_sigma_max_mps", options_.start_current_sigma_mps);
    d.field("position_sigma_max_m", options_.start_position_sigma_m);
    d.field("timeout_s", options_.start_timeout_s);
    d.finish();
  }
  return false;
}

bool MissionRunner::cycle() {
  if (finished_) return false;
  sense_and_estimate();
  supervise();
  // Decide: events of this period into the net, which runs to quiescence.
  if (gating()) {
    // Anything for the net while the start waits — a supervisor's or a driver's event, an
    // operator's command — starts the mission first, so that it applies as it would have
    // without the wait (an abort aborts, a pause holds, a fault preempts to on_abort); a net
    // not yet started would drop it.
    std::string_view by;
    if (!pending_.empty()) by = mission_.net.label(pending_.front());
    else if (!io_events_.empty()) by = io_events_.front();
    else
      for (const RecordedInput& in : posted_)
        if (!in.name.empty() && in.name != kInputPlanStored) {
          by = in.name;
          break;
        }
    if (!by.empty()) {
      DetailWriter d(append("note", "nav.wait_interrupted").detail);
      d.field("by", by);
      nav_sigma_fields(d, nav_);
      d.field("waited_s", std::round(t_s_ * 100.0) / 100.0);
      d.finish();
      waiting_for_nav_ = false;
      start_pending_ = false;
      start_wait_s_ = t_s_;
      post_now(missions::kEventStart, options_.started_by);
    }
  }
  for (const engine::LabelId e : pending_) post_now(e);
  pending_.clear();
  for (const auto& e : io_events_) post_now(e);
  io_events_.clear();
  if (start_pending_ && start_gate()) {
    start_pending_ = false;
    start_wait_s_ = t_s_;
    post_now(missions::kEventStart, options_.started_by);
  }
  while (!start_pending_ && scripted_next_ < options_.scripted_events.size() &&
         options_.scripted_events[scripted_next_].first <= plan_t_s())
    post_now(options_.scripted_events[scripted_next_++].second, "script");
  while (!posted_.empty()) {
    RecordedInput& in = posted_.front();
    in.cycle = cycles_;
    apply_input(in);
    inputs_.push_back(std::move(in));
    posted_.pop_front();
  }
  executor_->step();
  const bool completed = executor_->tokens(mission_.places.completed) > 0;
  const bool aborted = executor_->tokens(mission_.places.aborted) > 0;
  guide();
  control_actuate(guidance_);
  account();
  t_s_ += dt_s_;
  ++cycles_;
  if (completed || aborted) {
    end_run(false);
    return false;
  }
  if (plan_t_s() >= time_limit_s_) {
    // Never cut a step short of its own timeout: it ends the step, and the net decides.
    bool waiting = false;
    for (std::size_t i = 0; i < behaviours_.size() && options_.time_limit_s <= 0; ++i)
      if (behaviours_[i] && mission_.steps[i].plan->timeout_s && step_clock_s_[i] <= *mission_.steps[i].plan->timeout_s)
        waiting = true;
    if (!waiting) {
      end_run(true);
      return false;
    }
  }
  return true;
}

void MissionRunner::hold_cycle() {
  if (!finished_) return;
  sense_and_estimate();
  tasks::GuidanceCommand g{};
  g.mode = tasks::GuidanceCommand::Mode::Stop;
  control_actuate(g);
  if (!live_ && t_s_ - end_t_s_ <= options_.after_s + 1e-9)
    hold_after_max_ = std::max(hold_after_max_.value_or(0.0), (position() - end_pos_).norm());
  account();
  t_s_ += dt_s_;
  ++cycles_;
}

void MissionRunner::release(std::string_view from) {
  if (!finished_ || released_) return;
  released_ = true;
  from_detail(append("operator", "release"), from);
}

RunReport MissionRunner::run(const std::function<void(const LoopSnapshot&)>& progress, std::uint64_t every) {
  const auto started = std::chrono::steady_clock::now();
  while (cycle())
    if (progress && cycles_ % every == 0) progress(snap_);
  while (t_s_ - end_t_s_ < options_.after_s - 1e-9) hold_cycle();
  wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return report();
}

RunReport MissionRunner::report() const {
  RunReport r;
  const bool completed = executor_->tokens(mission_.places.completed) > 0;
  const bool aborted = executor_->tokens(mission_.places.aborted) > 0;
  r.outcome = completed ? "completed" : aborted ? "aborted" : "failed";
  r.sim_time_s = t_s_;
  r.wall_time_s = wall_s_;
  CrossTrack survey;
  for (std::size_t i = 0; i < records_.size(); ++i) {
    const missions::PlanStep& plan_step = *mission_.steps[i].plan;
    if (plan_step.type != missions::PlanStep::Type::Primitive) continue;
    StepRecord s = records_[i];
    const CrossTrack& x = step_xt_[i];
    if (x.n > 0) {
      s.cross_track_rms_m = std::sqrt(x.sum2 / static_cast<double>(x.n));
      s.cross_track_max_m = x.max;
      if (plan_step.survey) survey.sum2 += x.sum2, survey.n += x.n;
    }
    r.steps.push_back(s);
  }
  if (survey.n > 0) r.survey_cross_track_rms_m = std::sqrt(survey.sum2 / static_cast<double>(survey.n));
  r.track_length_m = track_length_;
  r.cross_track_rms_m = xt_n_ ? std::sqrt(xt_sum2_ / static_cast<double>(xt_n_)) : 0.0;
  r.cross_track_max_m = xt_max_;
  r.nav_error_rms_m = nav_n_ ? std::sqrt(nav_sum2_ / static_cast<double>(nav_n_)) : 0.0;
  if (const auto& s = thrust_stats_; s.n > 0) {
    const double n = static_cast<double>(s.n);
    const double mean = s.diff_sum / n;
    r.thrust_diff_std_n = std::sqrt(std::max(0.0, s.diff_sum2 / n - mean * mean));
    r.thrust_reversals = s.reversals;
    r.thrust_rate_rms_nps = s.rate_n ? std::sqrt(s.rate_sum2 / static_cast<double>(s.rate_n)) : 0.0;
  }
  r.min_obstacle_distance_m = min_obstacle_;
  r.min_contact_distance_m = min_contact_;
  for (const tasks::EncounterRecord& e : colregs_.encounters()) {
    if (e.id == 0 || e.situation == tasks::Encounter::None) continue;
    EncounterReport x;
    x.situation = std::string(tasks::encounter_name(e.situation));
    x.contact = std::to_string(e.id);
    for (std::size_t k = 0; k < sim_contacts_.size(); ++k)
      if (sim_contacts_[k].id() == e.id) {
        x.contact = sim_contacts_[k].plan().name;
        x.cpa_m = contact_min_[k].first;
        x.t_cpa_s = contact_min_[k].second;
      }
    if (const tasks::ContactTrack* t = contacts_.find(e.id); t != nullptr && t->name[0] != '\0' && x.contact == std::to_string(e.id))
      x.contact = t->name.data();
    if (e.acted) {
      x.first_action_deg = math::rad_to_deg(e.first_action_rad);
      x.t_action_s = math::to_seconds(e.action_time.time_since_epoch());
      x.tcpa_at_action_s = e.tcpa_at_action_s;
      x.range_at_action_m = e.range_at_action_m;
    }
    // The oracle (docs/runtime.md): the safety distance kept; the give-way vessel alters to
    // starboard by at least 15° before the stand-on vessel may act; the stand-on vessel keeps
    // on until the rule lets it act, then, in a crossing, not to port (17(c)); overtaken, to
    // either side; overtaking keeps clear.
    const bool kept = !x.cpa_m || *x.cpa_m >= safety_distance_m_;
    const bool stand_on = e.situation == tasks::Encounter::CrossingStandOn || e.situation == tasks::Encounter::Overtaken;
    if (e.situation == tasks::Encounter::HeadOn || e.situation == tasks::Encounter::CrossingGiveWay)
      x.rule_ok = kept && e.acted && x.first_action_deg.value_or(0) >= 15.0 && e.tcpa_at_action_s > colregs_.stand_on_act_tcpa_s();
    else if (stand_on)
      x.rule_ok = kept && (!e.acted || (e.tcpa_at_action_s <= colregs_.stand_on_act_tcpa_s() + 1.0 &&
                                        (e.situation == tasks::Encounter::Overtaken || *x.first_action_deg > 0.0)));
    else
      x.rule_ok = kept;
    r.encounters.push_back(std::move(x));
  }
  r.geofence_breaches = breaches_;
  r.docked = docked_;
  r.dock_rel_speed_mps = dock_rel_speed_;
  r.miss_distance_m = miss_distance_;
  r.hold_after_max_m = hold_after_max_;
  if (battery_.present()) {
    r.energy_used_wh = battery_.used_j() / math::kJoulesPerWattHour;
    r.battery_soc_end = battery_.state_of_charge();
  }
  r.time_limited = time_limited_;
  r.start_wait_s = start_pending_ ? t_s_ : start_wait_s_;
  r.cycles = cycles_;
  return r;
}

}  // namespace gannet::runtime
