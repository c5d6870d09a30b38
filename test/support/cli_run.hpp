#pragma once
// Runs a command line as a user would (through the shell) and captures exit code, stdout and
// stderr: the helper of the CLI tests.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace gannet::test {

struct CliRun {
  int exit_code = -1;  ///< -1 if the command could not run or was killed by a signal
  std::string out;     ///< stdout
  std::string err;     ///< stderr
};

/// Runs `binary args` with stderr sent to a temporary file named after `tag` and this process.
inline CliRun run_command(const std::string& binary, const std::string& args, const std::string& tag = "gannet_cli") {
  const auto err_file = std::filesystem::temp_directory_path() / (tag + "_err_" + std::to_string(::getpid()));
  const std::string cmd = binary + " " + args + " 2>" + err_file.string();
  CliRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  std::filesystem::remove(err_file);
  return r;
}

}  // namespace gannet::test
