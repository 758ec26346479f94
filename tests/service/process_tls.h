// Test certificates made with the `openssl` command (docs/operations.md shows the same
// commands): a CA, server certificates for 127.0.0.1 and localhost, client certificates. P-256
// keys (quick to make), valid two days. Files are PEM in the given directory.
#ifndef HOTFIRE_TESTS_SERVICE_PROCESS_TLS_H_
#define HOTFIRE_TESTS_SERVICE_PROCESS_TLS_H_

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "process_child.h"
#include "process_hotfired.h"

namespace hotfire::service::testing {

inline constexpr char kOpenssl[] = "/usr/bin/openssl";

struct KeyPair {
  std::string cert;  // paths
  std::string key;
};

class TestPki {
 public:
  explicit TestPki(const TempDir& dir) : dir_(dir) {}

  // A self-signed CA `name` (its certificate at .cert, its key at .key).
  KeyPair MakeCa(const std::string& name) {
    KeyPair ca{dir_.File(name + ".pem"), dir_.File(name + ".key")};
    Run({kOpenssl, "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-keyout",
         ca.key, "-out", ca.cert, "-days", "2", "-subj", "/CN=" + name});
    return ca;
  }
  // A certificate `name` signed by `ca`, for a server (127.0.0.1 and localhost) or a client.
  KeyPair MakeServer(const KeyPair& ca, const std::string& name) { return Make(ca, name, /*server=*/true); }
  KeyPair MakeClient(const KeyPair& ca, const std::string& name) { return Make(ca, name, /*server=*/false); }

 private:
  KeyPair Make(const KeyPair& ca, const std::string& name, bool server) {
    KeyPair pair{dir_.File(name + ".pem"), dir_.File(name + ".key")};
    const std::string csr = dir_.File(name + ".csr"), ext = dir_.File(name + ".ext");
    EXPECT_TRUE(WriteFileAtomically(ext, server ? "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
                                                  "extendedKeyUsage=serverAuth\n"
                                                : "extendedKeyUsage=clientAuth\n"));
    Run({kOpenssl, "req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-keyout",
         pair.key, "-out", csr, "-subj", "/CN=" + name});
    Run({kOpenssl, "x509", "-req", "-in", csr, "-CA", ca.cert, "-CAkey", ca.key, "-set_serial",
         absl::StrCat(++serial_), "-days", "2", "-extfile", ext, "-out", pair.cert});
    return pair;
  }
  void Run(const std::vector<std::string>& argv) {
    const std::string err = dir_.File("openssl.err");
    const ProcessResult result = RunProcess(argv, dir_.File("openssl.out"), err);
    EXPECT_EQ(result.exit_code, 0) << "openssl failed: " << ReadWholeFile(err);
  }

  const TempDir& dir_;
  int serial_ = 1000;
};

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_PROCESS_TLS_H_
