// `gannet shore` on the command line: usage errors say what is wrong and exit 64.
#include <gtest/gtest.h>

#include <cstdlib>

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

TEST(ShoreCli, RefusesATlsCertificateWithoutItsKey) {
  const auto r = shore("--vehicle a=https://127.0.0.1:1 --tls-cert /tmp/x.crt --listen 127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--tls-cert needs --tls-key too"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesAnUnloadableCaNamingIt) {
  const auto r = shore("--vehicle a=https://127.0.0.1:1 --tls-ca /nonexistent/fleet-ca.pem --listen 127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("/nonexistent/fleet-ca.pem"), std::string::npos) << r.err;
}

TEST(ShoreCli, RefusesAPlainVehicleWhenTlsIsConfiguredUnlessNamedReadOnly) {
  // Any readable PEM CA will do for the check: the test's own source tree has none, so make one.
  const std::string dir = ::testing::TempDir();
  const std::string ca = dir + "/gannet-cli-ca.crt";
  ASSERT_EQ(std::system(("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 "
                         "-subj /CN=cli-test -keyout '" + dir + "/gannet-cli-ca.key' -out '" + ca + "' >/dev/null 2>&1")
                            .c_str()),
            0);
  const auto r = shore("--vehicle a=http://127.0.0.1:1 --tls-ca " + ca + " --listen 127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--vehicle a: http://127.0.0.1:1 is plain http:// but --tls-ca is given"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--plain-vehicle a"), std::string::npos) << r.err;
}

TEST(SimCli, RefusesATlsKeyWithoutItsCertificate) {
  const auto r = gannet::test::run_command(GANNET_BINARY, "sim --serve 127.0.0.1:0 --tls-key /tmp/x.key", "gannet_sim_cli");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--tls-key needs --tls-cert too"), std::string::npos) << r.err;
}

TEST(SimCli, RefusesABadBrokerUrl) {
  const auto r = gannet::test::run_command(GANNET_BINARY, "sim --broker mqtt://:1883", "gannet_sim_cli");
  EXPECT_EQ(r.exit_code, 64);
  EXPECT_NE(r.err.find("--broker mqtt://:1883: no host"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace gannet::web
