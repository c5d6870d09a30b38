#pragma once
// Each group of `gannet` subcommands registers itself on the root CLI11 app.
// A command's callback stores its exit code in the referenced int.

#include <CLI/CLI.hpp>

namespace gannet::apps {

/// Exit codes shared by every command (issue contracts may add specific ones).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   ///< run-time failure (I/O, analysis incomplete, ...)
inline constexpr int kExitUsage = 64;    ///< bad command line (CLI11 parse errors also land here)

void register_net_commands(CLI::App& app, int& exit_code);
void register_demo_command(CLI::App& app, int& exit_code);
void register_vehicle_commands(CLI::App& app, int& exit_code);
void register_study_commands(CLI::App& app, int& exit_code);
void register_plan_commands(CLI::App& app, int& exit_code);
void register_sim_command(CLI::App& app, int& exit_code);
void register_run_command(CLI::App& app, int& exit_code);
void register_driver_commands(CLI::App& app, int& exit_code);
void register_shore_command(CLI::App& app, int& exit_code);
/// `plan import|export` (on the `plan` group registered before it) and `log export`.
void register_exchange_commands(CLI::App& app, int& exit_code);
void register_hil_command(CLI::App& app, int& exit_code);
void register_fleet_command(CLI::App& app, int& exit_code);

}  // namespace gannet::apps
