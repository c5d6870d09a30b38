#include "gannet/runtime/mission_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "gannet/math/angles.hpp"
#include "gannet/missions/survey_grid.hpp"
#include "gannet/primitives/primitive.hpp"
#include "gannet/runtime/vehicle_io.hpp"
#include "step_behaviour.hpp"

namespace gannet::runtime {

namespace {

math::Duration seconds(double s) { return std::chrono::duration_cast<math::Duration>(std::chrono::duration<double>(s)); }

}  // namespace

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
      allocation_(vehicle_.hull, vehicle_.thrusters) {
  max_speed_mps_ = vehicle_.model_max_speed_mps();
  live_ = options_.io && options_.io->live_navigation();
  if (options_.io && plan_.origin_lat_deg && plan_.origin_lon_deg)
    options_.io->set_mission_origin({math::deg_to_rad(*plan_.origin_lat_deg), math::deg_to_rad(*plan_.origin_lon_deg), 0.0});
  drivers::VehicleInitialState init;
  init.pos_ned_m = {plan_.start.north_m, plan_.start.east_m};
  sim_.reset(math::Time{}, init);
  for (tasks::SystemTask* t : std::initializer_list<tasks::SystemTask*>{&ekf_, &cf_, &heading_, &speed_, &allocation_}) {
    const auto diags = t->configure({});
    if (!diags.empty()) throw std::runtime_error("cannot configure " + std::string(t->name()) + ": " + diags[0].to_string());
    t->start(math::Time{});
  }
  {
    std::size_t k = 0;
    for (auto [task, fault] : std::initializer_list<std::pair<tasks::SystemTask*, const char*>>{
             {&ekf_, "navigation.fault"}, {&cf_, "navigation.fault"}, {&heading_, "control.fault"},
             {&speed_, "control.fault"}, {&allocation_, "control.fault"}}) {
      TaskSlot& slot = slots_[k++];
      slot.task = task;
      slot.fault_event = fault;
      slot.period = task->timing().period;
      slot.budget = task->timing().budget;
    }
  }
  engine::Executor::Options eo;
  if (auto abort = mission_.net.find_label(missions::kEventAbort)) eo.fault_event = *abort;
  executor_ = std::make_unique<engine::Executor>(mission_.net, static_cast<engine::ExecutorHost*>(this), eo);
  executor_->add_observer(static_cast<engine::ExecutorObserver*>(this));
  behaviours_.resize(mission_.steps.size());
  step_clock_s_.assign(mission_.steps.size(), 0.0);
  step_xt_.assign(mission_.steps.size(), {});
  for (const auto& s : mission_.steps) records_.push_back({s.id, "pending", -1, -1});
  std::sort(options_.scripted_events.begin(), options_.scripted_events.end());
  planned_length_m_ = std::max(1.0, options_.planned_length_m);
  planned_duration_s_ = std::max(1.0, options_.planned_duration_s);
  time_limit_s_ = options_.time_limit_s > 0 ? options_.time_limit_s
                  : plan_.limits.max_duration_s ? *plan_.limits.max_duration_s + 600.0
                                                : 4.0 * planned_duration_s_ + 600.0;
  last_pos_ = init.pos_ned_m;
  operator_events_.push_back(missions::kEventStart);  // gannet sim starts the mission at once
}

MissionRunner::~MissionRunner() = default;

void MissionRunner::post(std::string event) { posted_.push_back(std::move(event)); }

template <class F>
void MissionRunner::run_task(TaskSlot& slot, F&& update) {
  if (now_ < slot.next) return;
  // Absolute deadlines: the next run is one period after this one was due, not after now; a
  // task more than a period late has missed deadlines (counted) and restarts from now.
  slot.next += slot.period;
  if (slot.next <= now_) {
    ++slot.overruns;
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
  tasks::TaskEvent e;
  while (slot.task->poll_event(e)) {
    if (e.kind == tasks::TaskEventKind::Fault || e.kind == tasks::TaskEventKind::Failed) {
      ++slot.faults;
      slot.reason = e.code.empty() ? "fault" : e.code.data();
      pending_events_.emplace_back(slot.fault_event);
    }
  }
}

RunnerState MissionRunner::state() const {
  RunnerState st;
  st.executor = executor_->snapshot();
  st.steps = records_;
  st.step_clocks_s = step_clock_s_;
  for (std::size_t i = 0; i < behaviours_.size(); ++i)
    if (behaviours_[i]) st.running.emplace_back(i, behaviours_[i]->path_segment());
  for (const auto& r : restart_) st.running.push_back(r);  // restored, not yet re-created
  st.inputs = inputs_;
  st.cycles = cycles_;
  st.t_s = t_s_;
  st.last_seq = seq_;
  st.pos_ned_m = position();
  st.heading_rad = live_ ? nav_.heading_rad : sim_.truth().heading_rad;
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
  cycles_ = st.cycles;
  t_s_ = st.t_s;
  seq_ = st.last_seq;
  now_ = math::Time{} + dt_ * static_cast<math::Duration::rep>(st.cycles);
  operator_events_.clear();  // the start of the first run is in the restored marking
  while (scripted_next_ < options_.scripted_events.size() && options_.scripted_events[scripted_next_].first < t_s_)
    ++scripted_next_;
  drivers::VehicleInitialState init;
  init.pos_ned_m = st.pos_ned_m;
  init.heading_rad = st.heading_rad;
  sim_.reset(now_, init);
  last_pos_ = st.pos_ned_m;
}

std::vector<TaskHealth> MissionRunner::task_health() const {
  std::vector<TaskHealth> out;
  for (const TaskSlot& slot : slots_) {
    TaskHealth h;
    h.name = std::string(slot.task->name());
    const auto& health = slot.task->health();
    h.state = !slot.task->running() ? "stopped" : health.level == tasks::HealthLevel::Fault ? "faulted" : "running";
    h.rate_hz = 1.0 / std::chrono::duration<double>(slot.period).count();
    h.budget_us = std::chrono::duration<double, std::micro>(slot.budget).count();
    const std::size_t n = std::min(slot.samples, slot.exec_us.size());
    if (n > 0) {
      std::array<float, 128> v = slot.exec_us;
      std::sort(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
      h.exec_us_p99 = v[std::min(n - 1, static_cast<std::size_t>(0.99 * static_cast<double>(n)))];
    }
    h.overruns = slot.overruns;
    h.faults = slot.faults;
    h.reason = health.reason.empty() ? slot.reason : std::string(health.reason);
    out.push_back(std::move(h));
  }
  if (options_.io)
    for (const auto& d : options_.io->health())
      out.push_back({"driver." + d.name, d.state, 0, 0, 0, 0, d.health == "fault" ? 1u : 0u, d.reason});
  return out;
}

void MissionRunner::note(std::string kind, std::string name, std::string step) {
  log_.push_back({++seq_, t_s_, std::move(kind), std::move(name), std::move(step)});
}

int MissionRunner::step_of(engine::TransitionId t) const {
  return t < mission_.transition_source.size() ? mission_.transition_source[t].step : -1;
}

void MissionRunner::post_now(const std::string& event) {
  const auto label = mission_.net.find_label(event);
  const bool used = label && executor_->post(*label);
  log_.push_back({++seq_, t_s_, used ? "event" : "ignored", event, ""});
}

void MissionRunner::action(engine::LabelId action, engine::TransitionId t) {
  const int idx = step_of(t);
  if (idx < 0) return;
  const auto i = static_cast<std::size_t>(idx);
  const std::string_view name = mission_.net.label(action);
  if (name == primitives::kActionStart) {
    const missions::PlanStep& step = *mission_.steps[i].plan;
    BehaviourContext c{t_s_, 0, dt_s_, now_, &nav_, &plan_, max_speed_mps_};
    behaviours_[i] = make_behaviour(step, nav_, c);
    step_clock_s_[i] = 0;
  } else if (name == primitives::kActionStop) {
    behaviours_[i].reset();
  }
}

void MissionRunner::on_fired(engine::TransitionId t, std::uint64_t) noexcept {
  const int idx = step_of(t);
  const std::string& id = mission_.net.transition(t).id;
  log_.push_back({++seq_, t_s_, "fired", id, idx >= 0 ? mission_.steps[static_cast<std::size_t>(idx)].id : ""});
  if (idx < 0) return;
  StepRecord& rec = records_[static_cast<std::size_t>(idx)];
  const std::string prefix = rec.id + ".";
  if (id.rfind(prefix, 0) != 0) return;
  const std::string local = id.substr(prefix.size());
  auto begin = [&] {
    rec.state = "running";
    if (rec.t_start < 0) rec.t_start = t_s_;
  };
  auto end = [&](const char* state) {
    rec.state = state;
    rec.t_end = t_s_;
  };
  if (local == "start" || local == "fork" || local == "begin") begin();
  if (local == "raise" || local == "raise_again" || local == "pass") begin(), end("done");
  if (local == "finish" || local == "join" || local == "end") end("done");
  if (local == "fail" || local == "time_out") end("failed");
  if (local == "preempt") end("aborted");
}

void MissionRunner::on_event_dropped(engine::LabelId e) noexcept {
  log_.push_back({++seq_, t_s_, "dropped", std::string(mission_.net.label(e)), ""});
}

void MissionRunner::sense_and_estimate() {
  const math::Time now = now_;
  if (live_) {
    struct Filters final : NavSink {
      tasks::EkfNavigationTask& ekf;
      tasks::ComplementaryNavigationTask& cf;
      Filters(tasks::EkfNavigationTask& e, tasks::ComplementaryNavigationTask& c) : ekf(e), cf(c) {}
      void push(const math::GpsFix& s) noexcept override { ekf.push(s), cf.push(s); }
      void push(const math::HeadingSample& s) noexcept override { ekf.push(s), cf.push(s); }
      void push(const math::DopplerSample& s) noexcept override { ekf.push(s), cf.push(s); }
      void push(const math::ImuSample& s) noexcept override { ekf.push(s), cf.push(s); }
    } filters(ekf_, cf_);
    options_.io->sense(now, filters);
  } else {
    sensors_.sample(sim_.truth());
  }
  math::GpsFix g;
  math::HeadingSample h;
  math::ImuSample m;
  math::DopplerSample d;
  while (sensors_.pop_gps(now, g)) ekf_.push(g), cf_.push(g);
  while (sensors_.pop_heading(now, h)) ekf_.push(h), cf_.push(h);
  while (sensors_.pop_imu(now, m)) ekf_.push(m), cf_.push(m);
  while (sensors_.pop_doppler(now, d)) ekf_.push(d), cf_.push(d);
  run_task(slots_[0], [&] { ekf_.update(now, slots_[0].period); });
  run_task(slots_[1], [&] { cf_.update(now, slots_[1].period); });
  // The EKF (REFERENCE.md §2.2) gives heading, rates and water-relative velocity; it has no
  // current state, so under a current its position lags. The DELFIM complementary filter
  // (§1.1) estimates position together with the water current from GPS and Doppler: position
  // and current come from it.
  // The EKF (REFERENCE.md §2.2) gives heading, rates and velocity; it has no current state,
  // so under a current its position is biased. The DELFIM complementary filter (§1.1)
  // estimates position with the water current from GPS and Doppler: position and current
  // come from it. (Blending the two with a low-passed bias was tried: better in still water,
  // worse under a 0.2 m/s current; see docs/validation.md.)
  nav_ = ekf_.nav_state();
  const math::NavState& cf = cf_.nav_state();
  if (nav_.valid && cf.valid) {
    nav_.pos_ned_m = cf.pos_ned_m;
    nav_.current_valid = cf.current_valid;
    nav_.current_ned_mps = cf.current_ned_mps;
  }
}

math::Vec2 MissionRunner::position() const noexcept {
  if (!live_) return sim_.truth().pos_ned_m;
  return nav_.valid ? nav_.pos_ned_m : last_pos_;
}

void MissionRunner::supervise() {
  if (options_.io) options_.io->poll_events(pending_events_);
  const auto& fence = plan_.limits.geofence;
  if (fence.size() >= 3) {
    std::vector<missions::Point2> poly;
    for (const auto& p : fence) poly.push_back(p.ned);
    // Onboard the supervisor sees the estimate; the report counts true breaches.
    const math::Vec2 est = nav_.valid ? nav_.pos_ned_m : position();
    if (!geofence_reported_ && !missions::point_in_polygon({est.x(), est.y()}, poly)) {
      geofence_reported_ = true;
      pending_events_.push_back("geofence.breach");
    }
    const math::Vec2 tru = position();
    const bool outside = !missions::point_in_polygon({tru.x(), tru.y()}, poly);
    if (outside && !was_outside_) ++breaches_;
    was_outside_ = outside;
  }
  if (plan_.limits.max_duration_s && !time_reported_ && t_s_ > *plan_.limits.max_duration_s) {
    time_reported_ = true;
    pending_events_.push_back("mission.time_exceeded");
  }
}

void MissionRunner::guide_control_actuate() {
  const bool paused = executor_->tokens(mission_.places.paused) > 0;
  tasks::GuidanceCommand g;
  g.stamp = now_;
  g.mode = tasks::GuidanceCommand::Mode::Stop;
  std::string current;
  double step_progress = 0;
  snap_.cross_track_m = 0;
  if (!restart_.empty() && nav_.valid) {  // after a restore: the running steps' behaviours
    for (const auto& [i, segment] : restart_) {
      BehaviourContext c{t_s_, step_clock_s_[i], dt_s_, now_, &nav_, &plan_, max_speed_mps_};
      behaviours_[i] = make_behaviour(*mission_.steps[i].plan, nav_, c, segment);
    }
    restart_.clear();
  }
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    StepBehaviour* b = behaviours_[i].get();
    if (b == nullptr) continue;
    const missions::PlanStep& step = *mission_.steps[i].plan;
    if (paused) {  // timers frozen, no progress
      if (b->motion() || current.empty()) current = step.id;
      continue;
    }
    step_clock_s_[i] += dt_s_;
    BehaviourContext c{t_s_, step_clock_s_[i], dt_s_, now_, &nav_, &plan_, max_speed_mps_};
    tasks::GuidanceCommand out = g;
    const auto status = b->update(c, out);
    if (b->motion()) {
      g = out;
      current = step.id;
      step_progress = b->progress();
      // Scored on the true position: what the survey really covered.
      if (auto xt = b->cross_track_at(position())) {
        snap_.cross_track_m = *xt;
        xt_sum2_ += *xt * *xt;
        xt_max_ = std::max(xt_max_, std::abs(*xt));
        ++xt_n_;
        CrossTrack& sx = step_xt_[i];
        sx.sum2 += *xt * *xt;
        sx.max = std::max(sx.max, std::abs(*xt));
        ++sx.n;
      }
      if (auto m = b->miss_distance_m()) miss_distance_ = std::min(miss_distance_.value_or(1e18), *m);
      if (auto d = b->docked()) docked_ = *d || docked_.value_or(false);
      if (auto r = b->dock_rel_speed_mps()) dock_rel_speed_ = *r;
    } else if (current.empty()) {
      current = step.id;
    }
    if (status == StepBehaviour::Status::Done) pending_events_.push_back(step.id + ".done");
    if (status == StepBehaviour::Status::Failed) pending_events_.push_back(step.id + ".failed");
    if (step.timeout_s && step_clock_s_[i] > *step.timeout_s && step_clock_s_[i] - dt_s_ <= *step.timeout_s)
      pending_events_.push_back(step.id + ".timeout");
  }
  // Paused, or nothing moving the vehicle after the end: hold position.
  const bool ended = executor_->tokens(mission_.places.completed) > 0 || executor_->tokens(mission_.places.aborted) > 0;
  if (paused || (ended && g.mode == tasks::GuidanceCommand::Mode::Stop)) {
    if (!hold_point_) hold_point_ = nav_.valid ? nav_.pos_ned_m : position();
    BehaviourContext c{t_s_, 0, dt_s_, now_, &nav_, &plan_, max_speed_mps_};
    g = hold_point(c, *hold_point_, 3.0, std::min(0.8, max_speed_mps_));
  } else {
    hold_point_.reset();
  }
  snap_.paused = paused;
  snap_.step = current;
  snap_.step_progress = step_progress;
  snap_.step_eta_s = -1;
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    if (!behaviours_[i] || mission_.steps[i].id != current) continue;
    const missions::PlanStep& step = *mission_.steps[i].plan;
    const double elapsed = step_clock_s_[i];
    if (step_progress > 0.02)
      snap_.step_eta_s = elapsed * (1 - step_progress) / step_progress;  // at the pace so far
    else if (const double d = step.number("duration_s", -1); d > 0)
      snap_.step_eta_s = std::max(0.0, d - elapsed);  // timed steps: wait, hold, station keep
    if (const double d = step.number("duration_s", -1); d > 0 && step_progress <= 0) {
      snap_.step_progress = std::clamp(elapsed / d, 0.0, 1.0);
      snap_.step_eta_s = std::max(0.0, d - elapsed);
    }
    break;
  }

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
  if (options_.io) {
    // The drivers carry the command; what the actuators report applied is what moves the
    // simulated plant (when there is one) and what the EKF's model takes.
    const math::ThrusterCommand applied = options_.io->actuate(command_, now_);
    ekf_.push(applied);
    if (!live_) sim_.step(applied, dt_);
  } else {
    ekf_.push(command_);
    sim_.step(command_, dt_);
  }
  now_ += dt_;
}

void MissionRunner::account() {
  const auto& tr = sim_.truth();
  const math::Vec2 pos = position();
  track_length_ += (pos - last_pos_).norm();
  last_pos_ = pos;
  if (nav_.valid && !live_) {
    nav_sum2_ += (nav_.pos_ned_m - pos).squaredNorm();
    ++nav_n_;
  }
  for (const auto& ob : plan_.obstacles) {
    const math::Vec2 c(ob.center.ned.north_m + ob.vel_north_mps * t_s_, ob.center.ned.east_m + ob.vel_east_mps * t_s_);
    const double d = (pos - c).norm() - ob.radius_m;
    min_obstacle_ = std::min(min_obstacle_.value_or(1e18), d);
  }
  if (last_track_t_ < 0 || t_s_ - last_track_t_ >= 1.0) {
    last_track_t_ = t_s_;
    true_track_.push_back(pos);
    est_track_.push_back(nav_.valid ? nav_.pos_ned_m : pos);
  }
  snap_.t_s = t_s_;
  constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  snap_.true_pos = live_ ? math::Vec2(kUnknown, kUnknown) : pos;
  snap_.true_heading_rad = live_ ? kUnknown : tr.heading_rad;
  snap_.est_pos = nav_.valid ? nav_.pos_ned_m : pos;
  snap_.est_heading_rad = nav_.heading_rad;
  snap_.speed_mps = live_ ? nav_.vel_ned_mps.norm() : tr.vel_ned_mps.norm();
  snap_.cmd_port_n = command_.port_n;
  snap_.cmd_stbd_n = command_.stbd_n;
  const double p = std::clamp(track_length_ / planned_length_m_, 0.0, 0.99);
  snap_.progress = p;
  snap_.eta_s = p > 0.05 ? t_s_ * (1 - p) / p : std::max(0.0, planned_duration_s_ - t_s_);
}

bool MissionRunner::cycle() {
  if (finished_) return false;
  sense_and_estimate();
  supervise();
  while (scripted_next_ < options_.scripted_events.size() && options_.scripted_events[scripted_next_].first <= t_s_)
    operator_events_.push_back(options_.scripted_events[scripted_next_++].second);
  // Decide: events of this period into the net, which runs to quiescence.
  for (const auto& e : pending_events_) post_now(e);
  pending_events_.clear();
  while (!operator_events_.empty()) {
    post_now(operator_events_.front());
    operator_events_.pop_front();
  }
  while (!posted_.empty()) {
    inputs_.emplace_back(cycles_, posted_.front());
    post_now(posted_.front());
    posted_.pop_front();
  }
  executor_->step();
  const bool completed = executor_->tokens(mission_.places.completed) > 0;
  const bool aborted = executor_->tokens(mission_.places.aborted) > 0;
  guide_control_actuate();
  account();
  t_s_ += dt_s_;
  ++cycles_;
  if (completed || aborted || t_s_ >= time_limit_s_) {
    finished_ = true;
    for (auto& r : records_)
      if (r.state == "pending") r.state = "skipped";
    return false;
  }
  return true;
}

RunReport MissionRunner::run(const std::function<void(const LoopSnapshot&)>& progress, std::uint64_t every) {
  const auto started = std::chrono::steady_clock::now();
  while (cycle())
    if (progress && cycles_ % every == 0) progress(snap_);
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
  r.min_obstacle_distance_m = min_obstacle_;
  r.geofence_breaches = breaches_;
  r.docked = docked_;
  r.dock_rel_speed_mps = dock_rel_speed_;
  r.miss_distance_m = miss_distance_;
  r.cycles = cycles_;
  return r;
}

}  // namespace gannet::runtime
