#pragma once
// The built-in kinds' behaviour factories (primitive.cpp registers them with their kinds).

#include "gannet/primitives/behaviour.hpp"
#include "gannet/primitives/primitive.hpp"

namespace gannet::primitives::detail {

std::unique_ptr<Behaviour> make_goto(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_follow_path(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_survey_grid(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_hold_heading(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_station_keep(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_wait(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_intercept(const StepArgs& a, const BehaviourSetup& s);
std::unique_ptr<Behaviour> make_dock(const StepArgs& a, const BehaviourSetup& s);

/// A behaviour that fails at once with `code` (a task refused its parameters, no target...).
std::unique_ptr<Behaviour> make_failed(std::string_view code, bool motion);

}  // namespace gannet::primitives::detail
