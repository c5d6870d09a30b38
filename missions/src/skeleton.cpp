#include "gannet/missions/skeleton.hpp"

#include <functional>

namespace gannet::missions {

namespace {

using engine::PlaceId;
using engine::TransitionId;

class Builder {
 public:
  explicit Builder(const Plan& plan) : plan_(plan), b_(plan.name + ".skeleton") {}

  Skeleton run() {
    const PlaceId start = b_.add_place("start", 1);
    const PlaceId exit = sequence(plan_.steps, start);
    out_.completed = b_.add_place("completed");
    const TransitionId done = b_.add_transition("complete");
    b_.add_input(done, exit);
    b_.add_output(done, out_.completed);
    out_.net = b_.build();
    return std::move(out_);
  }

 private:
  PlaceId fresh(const std::string& hint) { return b_.add_place(hint + "#" + std::to_string(counter_++)); }

  PlaceId signal(const std::string& name) {
    auto it = signals_.find(name);
    if (it != signals_.end()) return it->second;
    const PlaceId p = b_.add_place("signal." + name);
    signals_[name] = p;
    return p;
  }

  PlaceId sequence(const std::vector<PlanStep>& steps, PlaceId cur) {
    for (const PlanStep& s : steps) cur = step(s, cur);
    return cur;
  }

  PlaceId step(const PlanStep& s, PlaceId cur) {
    switch (s.type) {
      case PlanStep::Type::Primitive: {
        out_.positions.emplace_back(&s, cur);
        const std::string& kind = s.kind->name;
        if (kind == "signal") {
          const PlaceId sig = signal(s.text("name"));
          const PlaceId next = fresh(s.id + ".done");
          const TransitionId raise = b_.add_transition(s.id + ".raise");
          b_.add_input(raise, cur);
          b_.add_output(raise, next);
          b_.add_inhibitor(raise, sig);
          b_.add_output(raise, sig);
          const TransitionId again = b_.add_transition(s.id + ".raise_again");
          b_.add_input(again, cur);
          b_.add_output(again, next);
          b_.add_read(again, sig);
          return next;
        }
        if (kind == "wait_signal") {
          out_.waits.emplace_back(&s, cur);
          const PlaceId next = fresh(s.id + ".done");
          const TransitionId pass = b_.add_transition(s.id + ".pass");
          b_.add_input(pass, cur);
          b_.add_read(pass, signal(s.text("name")));
          b_.add_output(pass, next);
          return next;
        }
        return cur;  // collapsed into the current run
      }
      case PlanStep::Type::Parallel: {
        const TransitionId fork = b_.add_transition(s.id + ".fork");
        const TransitionId join = b_.add_transition(s.id + ".join");
        b_.add_input(fork, cur);
        for (std::size_t k = 0; k < s.branches.size(); ++k) {
          const PlaceId entry = fresh(s.id + ".branch" + std::to_string(k));
          b_.add_output(fork, entry);
          b_.add_input(join, sequence(s.branches[k], entry));
        }
        const PlaceId next = fresh(s.id + ".done");
        b_.add_output(join, next);
        return next;
      }
      case PlanStep::Type::Repeat: {
        if (!contains_sync(s.body)) return sequence(s.body, cur);  // repeating cannot block
        const PlaceId loop = fresh(s.id + ".loop");
        std::vector<PlaceId> left;
        for (int k = 0; k <= s.repeat; ++k) left.push_back(fresh(s.id + ".left" + std::to_string(k)));
        const TransitionId begin = b_.add_transition(s.id + ".begin");
        b_.add_input(begin, cur);
        b_.add_output(begin, loop);
        b_.add_output(begin, left.back());
        const PlaceId body = fresh(s.id + ".body");
        for (int k = 1; k <= s.repeat; ++k) {
          const TransitionId it = b_.add_transition(s.id + ".iteration" + std::to_string(k));
          b_.add_input(it, loop);
          b_.add_input(it, left[static_cast<std::size_t>(k)]);
          b_.add_output(it, left[static_cast<std::size_t>(k - 1)]);
          b_.add_output(it, body);
        }
        const PlaceId body_exit = sequence(s.body, body);
        const TransitionId next_it = b_.add_transition(s.id + ".next");
        b_.add_input(next_it, body_exit);
        b_.add_output(next_it, loop);
        const PlaceId done = fresh(s.id + ".done");
        const TransitionId end = b_.add_transition(s.id + ".end");
        b_.add_input(end, loop);
        b_.add_input(end, left[0]);
        b_.add_output(end, done);
        return done;
      }
    }
    return cur;
  }

  static bool contains_sync(const std::vector<PlanStep>& steps) {
    for (const PlanStep& s : steps) {
      if (s.type == PlanStep::Type::Primitive &&
          (s.kind->name == "signal" || s.kind->name == "wait_signal"))
        return true;
      for (const auto& br : s.branches)
        if (contains_sync(br)) return true;
      if (contains_sync(s.body)) return true;
    }
    return false;
  }

  const Plan& plan_;
  engine::NetBuilder b_;
  Skeleton out_;
  std::map<std::string, PlaceId> signals_;
  int counter_ = 0;
};

}  // namespace

Skeleton build_skeleton(const Plan& plan) { return Builder(plan).run(); }

}  // namespace gannet::missions
