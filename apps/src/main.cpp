#include "commands.hpp"

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"gannet: Petri-net mission control for autonomous marine vehicles"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "gannet 0.1.0");
  int exit_code = gannet::apps::kExitOk;
  gannet::apps::register_net_commands(app, exit_code);
  gannet::apps::register_demo_command(app, exit_code);
  gannet::apps::register_vehicle_commands(app, exit_code);
  gannet::apps::register_study_commands(app, exit_code);
  gannet::apps::register_plan_commands(app, exit_code);
  gannet::apps::register_exchange_commands(app, exit_code);
  gannet::apps::register_sim_command(app, exit_code);
  gannet::apps::register_run_command(app, exit_code);
  gannet::apps::register_driver_commands(app, exit_code);
  gannet::apps::register_shore_command(app, exit_code);
  gannet::apps::register_hil_command(app, exit_code);
  gannet::apps::register_fleet_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One clear line, then a hint; never the whole help text for a typo.
    std::fprintf(stderr, "gannet: %s\nRun with --help for usage.\n", e.what());
    return gannet::apps::kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gannet: %s\n", e.what());
    return gannet::apps::kExitFailure;
  }
  return exit_code;
}
