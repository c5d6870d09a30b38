#include "gannet/engine/executor.hpp"

#include <algorithm>
#include <bit>
#include <exception>
#include <numeric>
#include <stdexcept>

namespace gannet::engine {

namespace {
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

std::uint32_t to_u32(std::size_t n) { return static_cast<std::uint32_t>(n); }
}  // namespace

Executor::Executor(const Net& net, ExecutorHost* host) : Executor(net, host, Options{}) {}

Executor::Executor(const Net& net, ExecutorHost* host, Options options)
    : net_(&net), host_(host), options_(options), marking_(net.initial_marking()) {
  const auto transitions = net.transitions();
  const std::size_t n = transitions.size();

  // Stable firing order: priority descending, then transition index.
  rank_to_id_.resize(n);
  std::iota(rank_to_id_.begin(), rank_to_id_.end(), TransitionId{0});
  std::stable_sort(rank_to_id_.begin(), rank_to_id_.end(), [&](TransitionId a, TransitionId b) {
    return transitions[a].priority > transitions[b].priority;
  });
  id_to_rank_.resize(n);
  for (std::uint32_t r = 0; r < n; ++r) id_to_rank_[rank_to_id_[r]] = r;

  // Which ranks test each place (input, read or inhibitor arc): those may change enabling
  // when the place's marking changes.
  std::vector<std::vector<std::uint32_t>> testers(net.place_count());
  for (std::uint32_t r = 0; r < n; ++r) {
    const Transition& t = transitions[rank_to_id_[r]];
    for (const auto* arcs : {&t.inputs, &t.reads, &t.inhibitors})
      for (const Arc& a : *arcs) testers[a.place].push_back(r);
  }

  ct_.resize(n);
  auto push_arcs = [&](const std::vector<Arc>& arcs) {
    Range range{to_u32(arcs_.size()), 0};
    arcs_.insert(arcs_.end(), arcs.begin(), arcs.end());
    range.end = to_u32(arcs_.size());
    return range;
  };
  std::vector<std::uint32_t> scratch;
  for (std::uint32_t r = 0; r < n; ++r) {
    const Transition& t = transitions[rank_to_id_[r]];
    CompiledTransition& c = ct_[r];
    c.inputs = push_arcs(t.inputs);
    c.outputs = push_arcs(t.outputs);
    c.reads = push_arcs(t.reads);
    c.inhibitors = push_arcs(t.inhibitors);
    c.event = t.event;
    c.guard = t.guard;
    c.actions = {to_u32(actions_.size()), 0};
    actions_.insert(actions_.end(), t.actions.begin(), t.actions.end());
    c.actions.end = to_u32(actions_.size());

    // Places whose marking actually changes when t fires (self-loops of equal weight don't).
    scratch.clear();
    auto net_change = [&](PlaceId p) {
      Tokens in = 0, out = 0;
      for (const Arc& a : t.inputs)
        if (a.place == p) in += a.weight;
      for (const Arc& a : t.outputs)
        if (a.place == p) out += a.weight;
      return in != out;
    };
    for (const auto* arcs : {&t.inputs, &t.outputs})
      for (const Arc& a : *arcs)
        if (net_change(a.place)) scratch.insert(scratch.end(), testers[a.place].begin(), testers[a.place].end());
    // Consuming t's event may disable t and its co-listeners.
    std::sort(scratch.begin(), scratch.end());
    scratch.erase(std::unique(scratch.begin(), scratch.end()), scratch.end());
    c.affected = {to_u32(affected_.size()), 0};
    affected_.insert(affected_.end(), scratch.begin(), scratch.end());
    c.affected.end = to_u32(affected_.size());
  }

  const std::size_t labels = net.labels().size();
  latched_.assign(labels, 0);
  listed_.assign(labels, 0);
  latched_list_.reserve(labels);
  std::vector<std::vector<std::uint32_t>> by_event(labels);
  for (std::uint32_t r = 0; r < n; ++r)
    if (ct_[r].event != kNoLabel) by_event[ct_[r].event].push_back(r);
  event_listeners_.resize(labels);
  for (std::size_t e = 0; e < labels; ++e) {
    event_listeners_[e] = {to_u32(listeners_.size()), 0};
    listeners_.insert(listeners_.end(), by_event[e].begin(), by_event[e].end());
    event_listeners_[e].end = to_u32(listeners_.size());
  }

  words_.assign((n + 63) / 64, 0);
  summary_.assign((words_.size() + 63) / 64 + 1, 0);
  recheck_all();
}

void Executor::add_observer(ExecutorObserver* observer) {
  if (observer != nullptr) observers_.push_back(observer);
}

bool Executor::check_enabled(std::uint32_t rank) const noexcept {
  const CompiledTransition& c = ct_[rank];
  if (c.event != kNoLabel && latched_[c.event] == 0) return false;
  for (std::uint32_t i = c.inputs.begin; i < c.inputs.end; ++i)
    if (marking_[arcs_[i].place] < arcs_[i].weight) return false;
  for (std::uint32_t i = c.reads.begin; i < c.reads.end; ++i)
    if (marking_[arcs_[i].place] < arcs_[i].weight) return false;
  for (std::uint32_t i = c.inhibitors.begin; i < c.inhibitors.end; ++i)
    if (marking_[arcs_[i].place] >= arcs_[i].weight) return false;
  return true;
}

bool Executor::enabled(TransitionId t) const noexcept {
  return t < id_to_rank_.size() && check_enabled(id_to_rank_[t]);
}

void Executor::set_bit(std::uint32_t rank) noexcept {
  const std::uint32_t w = rank >> 6;
  words_[w] |= std::uint64_t{1} << (rank & 63);
  summary_[w >> 6] |= std::uint64_t{1} << (w & 63);
}

void Executor::clear_bit(std::uint32_t rank) noexcept {
  const std::uint32_t w = rank >> 6;
  words_[w] &= ~(std::uint64_t{1} << (rank & 63));
  if (words_[w] == 0) summary_[w >> 6] &= ~(std::uint64_t{1} << (w & 63));
}

std::uint32_t Executor::find_from(std::uint32_t rank) const noexcept {
  std::uint32_t w = rank >> 6;
  if (w >= words_.size()) return kNone;
  const std::uint64_t first = words_[w] & (~std::uint64_t{0} << (rank & 63));
  if (first != 0) return (w << 6) + static_cast<std::uint32_t>(std::countr_zero(first));
  ++w;
  std::uint32_t s = w >> 6;
  if (s >= summary_.size()) return kNone;
  std::uint64_t bits = (w & 63) != 0 ? summary_[s] & (~std::uint64_t{0} << (w & 63)) : summary_[s];
  while (true) {
    if (bits != 0) {
      const std::uint32_t word = (s << 6) + static_cast<std::uint32_t>(std::countr_zero(bits));
      return (word << 6) + static_cast<std::uint32_t>(std::countr_zero(words_[word]));
    }
    if (++s >= summary_.size()) return kNone;
    bits = summary_[s];
  }
}

void Executor::recheck(std::uint32_t rank) noexcept {
  if (check_enabled(rank))
    set_bit(rank);
  else
    clear_bit(rank);
}

void Executor::recheck_all() noexcept {
  for (std::uint32_t r = 0; r < ct_.size(); ++r) recheck(r);
}

bool Executor::post(LabelId event) noexcept {
  if (event >= event_listeners_.size()) return false;
  const Range listeners = event_listeners_[event];
  if (listeners.begin == listeners.end) return false;
  if (latched_[event] != 0) return true;
  latched_[event] = 1;
  if (listed_[event] == 0) {
    listed_[event] = 1;
    latched_list_.push_back(event);  // at most one entry per label: capacity reserved, no allocation
  }
  for (std::uint32_t i = listeners.begin; i < listeners.end; ++i) recheck(listeners_[i]);
  return true;
}

void Executor::unlatch(LabelId event) noexcept {
  latched_[event] = 0;
  const Range listeners = event_listeners_[event];
  for (std::uint32_t i = listeners.begin; i < listeners.end; ++i) clear_bit(listeners_[i]);
}

void Executor::fire(std::uint32_t rank) noexcept {
  const CompiledTransition& c = ct_[rank];
  const TransitionId id = rank_to_id_[rank];
  ++firings_;
  for (std::uint32_t i = c.inputs.begin; i < c.inputs.end; ++i) marking_[arcs_[i].place] -= arcs_[i].weight;
  for (std::uint32_t i = c.outputs.begin; i < c.outputs.end; ++i) marking_[arcs_[i].place] += arcs_[i].weight;
  if (c.event != kNoLabel) unlatch(c.event);
  for (std::uint32_t i = c.affected.begin; i < c.affected.end; ++i) recheck(affected_[i]);

  if (!observers_.empty()) {
    for (ExecutorObserver* o : observers_) o->on_fired(id, firings_);
    // Report each place once with its net change (a place can be on both sides).
    auto report = [&](PlaceId p) {
      Tokens in = 0, out = 0;
      for (std::uint32_t i = c.inputs.begin; i < c.inputs.end; ++i)
        if (arcs_[i].place == p) in += arcs_[i].weight;
      for (std::uint32_t i = c.outputs.begin; i < c.outputs.end; ++i)
        if (arcs_[i].place == p) out += arcs_[i].weight;
      if (in == out) return;
      const Tokens after = marking_[p];
      const Tokens before = after - out + in;
      for (ExecutorObserver* o : observers_) o->on_marking_changed(p, before, after);
    };
    for (std::uint32_t i = c.inputs.begin; i < c.inputs.end; ++i) report(arcs_[i].place);
    for (std::uint32_t i = c.outputs.begin; i < c.outputs.end; ++i) {
      bool also_input = false;
      for (std::uint32_t j = c.inputs.begin; j < c.inputs.end; ++j) also_input |= arcs_[j].place == arcs_[i].place;
      if (!also_input) report(arcs_[i].place);
    }
  }

  if (host_ != nullptr) {
    for (std::uint32_t i = c.actions.begin; i < c.actions.end; ++i) {
      const LabelId action = actions_[i];
      try {
        host_->action(action, id);
      } catch (const std::exception& e) {
        for (ExecutorObserver* o : observers_) o->on_action_failed(id, action, e.what());
        post(options_.fault_event);
      } catch (...) {
        for (ExecutorObserver* o : observers_) o->on_action_failed(id, action, "unknown exception");
        post(options_.fault_event);
      }
    }
  }
}

StepResult Executor::step() noexcept {
  StepResult result;
  while (true) {
    std::uint32_t rank = find_from(0);
    // Skip transitions whose guard is false right now (guards are re-asked after each firing,
    // since actions may change what they test).
    while (rank != kNone && ct_[rank].guard != kNoLabel) {
      bool ok = false;
      if (host_ != nullptr) {
        try {
          ok = host_->guard(ct_[rank].guard, rank_to_id_[rank]);
        } catch (const std::exception& e) {
          for (ExecutorObserver* o : observers_) o->on_action_failed(rank_to_id_[rank], ct_[rank].guard, e.what());
        } catch (...) {
          for (ExecutorObserver* o : observers_)
            o->on_action_failed(rank_to_id_[rank], ct_[rank].guard, "unknown exception");
        }
      }
      if (ok) break;
      rank = find_from(rank + 1);
    }
    if (rank == kNone) break;
    if (result.firings >= options_.max_firings_per_step) {
      result.livelock = true;
      for (ExecutorObserver* o : observers_) o->on_livelock(result.firings);
      break;
    }
    fire(rank);
    ++result.firings;
  }
  for (LabelId e : latched_list_) {
    listed_[e] = 0;
    if (latched_[e] == 0) continue;
    unlatch(e);
    for (ExecutorObserver* o : observers_) o->on_event_dropped(e);
  }
  latched_list_.clear();
  return result;
}

ExecutorSnapshot Executor::snapshot() const {
  ExecutorSnapshot s;
  s.marking = marking_;
  for (LabelId e : latched_list_)
    if (latched_[e] != 0) s.latched_events.push_back(e);
  s.firings = firings_;
  return s;
}

void Executor::restore(const ExecutorSnapshot& s) {
  if (s.marking.size() != marking_.size())
    throw std::invalid_argument("snapshot has " + std::to_string(s.marking.size()) + " places, net has " +
                                std::to_string(marking_.size()));
  for (LabelId e : s.latched_events) {
    if (e >= event_listeners_.size() || event_listeners_[e].begin == event_listeners_[e].end)
      throw std::invalid_argument("snapshot latches label " + std::to_string(e) + ", which is no event of the net");
  }
  marking_ = s.marking;
  std::fill(latched_.begin(), latched_.end(), std::uint8_t{0});
  std::fill(listed_.begin(), listed_.end(), std::uint8_t{0});
  latched_list_.clear();
  for (LabelId e : s.latched_events) {
    if (latched_[e] != 0) continue;
    latched_[e] = 1;
    listed_[e] = 1;
    latched_list_.push_back(e);
  }
  firings_ = s.firings;
  recheck_all();
}

}  // namespace gannet::engine
