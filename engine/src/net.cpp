#include "gannet/engine/net.hpp"

#include <algorithm>

namespace gannet::engine {

std::optional<LabelId> Net::find_label(std::string_view name) const {
  auto it = label_index_.find(std::string(name));
  if (it == label_index_.end()) return std::nullopt;
  return it->second;
}

std::optional<PlaceId> Net::find_place(std::string_view id) const {
  auto it = place_index_.find(std::string(id));
  if (it == place_index_.end()) return std::nullopt;
  return it->second;
}

std::optional<TransitionId> Net::find_transition(std::string_view id) const {
  auto it = transition_index_.find(std::string(id));
  if (it == transition_index_.end()) return std::nullopt;
  return it->second;
}

std::vector<Tokens> Net::initial_marking() const {
  std::vector<Tokens> m(places_.size());
  for (std::size_t i = 0; i < places_.size(); ++i) m[i] = places_[i].initial;
  return m;
}

bool Net::is_plain_pt() const noexcept {
  return std::all_of(transitions_.begin(), transitions_.end(), [](const Transition& t) {
    return t.reads.empty() && t.inhibitors.empty() && t.priority == 0 && t.unconditional();
  });
}

NetBuilder::NetBuilder(std::string net_name) { net_.name_ = std::move(net_name); }

PlaceId NetBuilder::add_place(std::string id, Tokens initial, std::string name) {
  if (id.empty()) throw NetError("place id must not be empty");
  const auto pid = static_cast<PlaceId>(net_.places_.size());
  if (net_.transition_index_.count(id) != 0) throw NetError("place id '" + id + "' is already a transition id");
  auto [it, inserted] = net_.place_index_.emplace(id, pid);
  if (!inserted) throw NetError("duplicate place id '" + id + "'");
  net_.places_.push_back(Place{std::move(id), std::move(name), initial});
  return pid;
}

TransitionId NetBuilder::add_transition(std::string id, std::int32_t priority, std::string name) {
  if (id.empty()) throw NetError("transition id must not be empty");
  const auto tid = static_cast<TransitionId>(net_.transitions_.size());
  if (net_.place_index_.count(id) != 0) throw NetError("transition id '" + id + "' is already a place id");
  auto [it, inserted] = net_.transition_index_.emplace(id, tid);
  if (!inserted) throw NetError("duplicate transition id '" + id + "'");
  Transition t;
  t.id = std::move(id);
  t.name = std::move(name);
  t.priority = priority;
  net_.transitions_.push_back(std::move(t));
  return tid;
}

Transition& NetBuilder::tr(TransitionId t) {
  if (t >= net_.transitions_.size()) throw NetError("unknown transition index " + std::to_string(t));
  return net_.transitions_[t];
}

void NetBuilder::check_place(PlaceId p) const {
  if (p >= net_.places_.size()) throw NetError("unknown place index " + std::to_string(p));
}

void NetBuilder::add_input(TransitionId t, PlaceId p, Tokens weight) {
  check_place(p);
  tr(t).inputs.push_back({p, weight});
}
void NetBuilder::add_output(TransitionId t, PlaceId p, Tokens weight) {
  check_place(p);
  tr(t).outputs.push_back({p, weight});
}
void NetBuilder::add_read(TransitionId t, PlaceId p, Tokens weight) {
  check_place(p);
  tr(t).reads.push_back({p, weight});
}
void NetBuilder::add_inhibitor(TransitionId t, PlaceId p, Tokens weight) {
  check_place(p);
  if (weight == 0) throw NetError("inhibitor arc weight must be at least 1");
  tr(t).inhibitors.push_back({p, weight});
}

LabelId NetBuilder::intern(std::string_view label) {
  if (label.empty()) throw NetError("label must not be empty");
  std::string key(label);
  auto it = net_.label_index_.find(key);
  if (it != net_.label_index_.end()) return it->second;
  const auto id = static_cast<LabelId>(net_.labels_.size());
  net_.labels_.push_back(key);
  net_.label_index_.emplace(std::move(key), id);
  return id;
}

void NetBuilder::set_event(TransitionId t, std::string_view event) { tr(t).event = intern(event); }
void NetBuilder::set_guard(TransitionId t, std::string_view guard) { tr(t).guard = intern(guard); }
void NetBuilder::add_action(TransitionId t, std::string_view action) {
  tr(t).actions.push_back(intern(action));
}
void NetBuilder::set_priority(TransitionId t, std::int32_t priority) { tr(t).priority = priority; }
void NetBuilder::set_initial(PlaceId p, Tokens tokens) {
  check_place(p);
  net_.places_[p].initial = tokens;
}

std::optional<PlaceId> NetBuilder::find_place(std::string_view id) const {
  auto it = net_.place_index_.find(std::string(id));
  if (it == net_.place_index_.end()) return std::nullopt;
  return it->second;
}

std::optional<TransitionId> NetBuilder::find_transition(std::string_view id) const {
  auto it = net_.transition_index_.find(std::string(id));
  if (it == net_.transition_index_.end()) return std::nullopt;
  return it->second;
}

NetBuilder::SubnetMap NetBuilder::add_subnet(const Net& sub, std::string_view prefix,
                                             const std::unordered_map<std::string, PlaceId>& fuse) {
  return add_subnet(sub, prefix, fuse, [](std::string_view label) { return std::string(label); });
}

NetBuilder::SubnetMap NetBuilder::add_subnet(const Net& sub, std::string_view prefix,
                                             const std::unordered_map<std::string, PlaceId>& fuse,
                                             const std::function<std::string(std::string_view)>& rename_label) {
  auto qualify = [&](const std::string& id) {
    return prefix.empty() ? id : std::string(prefix) + "." + id;
  };
  SubnetMap map;
  map.places.reserve(sub.place_count());
  for (const Place& p : sub.places()) {
    if (auto f = fuse.find(p.id); f != fuse.end()) {
      check_place(f->second);
      net_.places_[f->second].initial += p.initial;
      map.places.push_back(f->second);
    } else {
      map.places.push_back(add_place(qualify(p.id), p.initial, p.name));
    }
  }
  map.transitions.reserve(sub.transition_count());
  for (const Transition& t : sub.transitions()) {
    const TransitionId nt = add_transition(qualify(t.id), t.priority, t.name);
    auto remap = [&](const std::vector<Arc>& arcs) {
      std::vector<Arc> out;
      out.reserve(arcs.size());
      for (const Arc& a : arcs) out.push_back({map.places[a.place], a.weight});
      return out;
    };
    Transition& dst = net_.transitions_[nt];
    dst.inputs = remap(t.inputs);
    dst.outputs = remap(t.outputs);
    dst.reads = remap(t.reads);
    dst.inhibitors = remap(t.inhibitors);
    if (t.event != kNoLabel) dst.event = intern(rename_label(sub.label(t.event)));
    if (t.guard != kNoLabel) dst.guard = intern(rename_label(sub.label(t.guard)));
    for (LabelId a : t.actions) dst.actions.push_back(intern(rename_label(sub.label(a))));
    map.transitions.push_back(nt);
  }
  return map;
}

namespace {
// Merges arcs to the same place: weights add for inputs/outputs; for read arcs the
// strongest requirement wins; for inhibitors the tightest (smallest) bound wins.
enum class Merge { Sum, Max, Min };
void merge_arcs(std::vector<Arc>& arcs, Merge how) {
  std::sort(arcs.begin(), arcs.end(), [](const Arc& a, const Arc& b) { return a.place < b.place; });
  std::vector<Arc> out;
  out.reserve(arcs.size());
  for (const Arc& a : arcs) {
    if (!out.empty() && out.back().place == a.place) {
      Tokens& w = out.back().weight;
      switch (how) {
        case Merge::Sum: w += a.weight; break;
        case Merge::Max: w = std::max(w, a.weight); break;
        case Merge::Min: w = std::min(w, a.weight); break;
      }
    } else {
      out.push_back(a);
    }
  }
  // Zero-weight input/output/read arcs have no effect on enabling or firing.
  if (how != Merge::Min) std::erase_if(out, [](const Arc& a) { return a.weight == 0; });
  arcs = std::move(out);
}
}  // namespace

Net NetBuilder::build() {
  for (Transition& t : net_.transitions_) {
    merge_arcs(t.inputs, Merge::Sum);
    merge_arcs(t.outputs, Merge::Sum);
    merge_arcs(t.reads, Merge::Max);
    merge_arcs(t.inhibitors, Merge::Min);
  }
  Net out = std::move(net_);
  net_ = Net{};
  return out;
}

}  // namespace gannet::engine
