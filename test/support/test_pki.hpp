#pragma once
// A throwaway PKI for TLS tests, made with Debian's openssl CLI in a test's own folder: a CA,
// a server certificate it signed for 127.0.0.1 (and localhost), a certificate of the same CA
// for another address (host verification), a second unrelated CA (a client with the wrong CA)
// and a mosquitto password file (broker authentication).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace gannet::test {

struct TestPki {
  std::filesystem::path ca, server_crt, server_key, other_ca, other_host_crt, other_host_key, passwd;
};

inline void pki_sh(const std::string& cmd) { ASSERT_EQ(std::system((cmd + " >/dev/null 2>&1").c_str()), 0) << cmd; }

/// Writes the PKI into `d`. `with_passwd`: also mosquitto_passwd's file (user fleet,
/// password secret-pw), which needs the mosquitto package.
inline TestPki make_test_pki(const std::filesystem::path& d, bool with_passwd = false) {
  const std::string ec = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1";
  const std::string q = "'" + d.string() + "/";
  pki_sh("openssl req -x509 " + ec + " -subj /CN=gannet-test-ca -keyout " + q + "ca.key' -out " + q + "ca.crt'");
  pki_sh("openssl req -x509 " + ec + " -subj /CN=another-ca -keyout " + q + "other.key' -out " + q + "other.crt'");
  const auto leaf = [&](const std::string& name, const std::string& cn, const std::string& san) {
    pki_sh("openssl req " + ec + " -subj /CN=" + cn + " -keyout " + q + name + ".key' -out " + q + name + ".csr'");
    {
      std::ofstream ext(d / (name + ".cnf"));
      ext << "subjectAltName=" << san << "\n";
    }
    pki_sh("openssl x509 -req -days 1 -in " + q + name + ".csr' -CA " + q + "ca.crt' -CAkey " + q +
           "ca.key' -CAcreateserial -extfile " + q + name + ".cnf' -out " + q + name + ".crt'");
  };
  leaf("server", "127.0.0.1", "IP:127.0.0.1,DNS:localhost");
  leaf("elsewhere", "10.9.8.7", "IP:10.9.8.7,DNS:boat.invalid");
  if (with_passwd) pki_sh("mosquitto_passwd -c -b " + q + "passwd' fleet secret-pw");
  return {d / "ca.crt", d / "server.crt", d / "server.key", d / "other.crt", d / "elsewhere.crt", d / "elsewhere.key",
          d / "passwd"};
}

}  // namespace gannet::test
