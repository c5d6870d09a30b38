// `gannet shore` on the command line: usage errors say what is wrong and exit 64.
#include <gtest/gtest.h>

#include "cli_run.hpp"

namespace gannet::web {
namespace {

gannet::test::CliRun shore(const std::string& args) { return gannet::test::run_command(GANNET_BINARY, "shore " + args, "gannet_shore_cli"); }

TEST(ShoreCli, NeedsAVehicle) {
  const auto r = shore("");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--vehicle"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesAMalformedVehicle) {
  const auto r = shore("--vehicle delfim:8080");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("NAME=http://HOST:PORT"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesATokenForAnUnknownVehicle) {
  const auto r = shore("--vehicle a=http://127.0.0.1:1 --vehicle-token b=t");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("unknown vehicle \"b\""), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesABadListenAddress) {
  const auto r = shore("--vehicle a=http://127.0.0.1:1 --listen 127.0.0.1:notaport");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("ADDR:PORT"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesABadBrokerUrlNamingWhatIsWrong) {
  auto r = shore("--broker http://127.0.0.1:1883");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--broker http://127.0.0.1:1883: expected mqtt://"), std::string::npos) << r.err;
  r = shore("--broker mqtt://127.0.0.1:70000");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("port"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesMqttsWithoutACaOrWithAnUnreadableOne) {
  auto r = shore("--broker mqtts://127.0.0.1:8883 --listen 127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--tls-ca"), std::string::npos) << r.err;
  r = shore("--broker mqtts://127.0.0.1:8883 --tls-ca /nonexistent/ca.pem --listen 127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("/nonexistent/ca.pem cannot be read"), std::string::npos) << r.err;
}

TEST(SimCli, RefusesABadBrokerUrl) {
  const auto r = gannet::test::run_command(GANNET_BINARY, "sim --broker mqtt://:1883", "gannet_sim_cli");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--broker mqtt://:1883: no host"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace gannet::web
