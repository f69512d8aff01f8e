#include "orchestrator/cli/security_command.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "orchestrator/core/command_line.h"
#include "orchestrator/studies/python_script.h"
#include "plant/common/error.h"
#include "plant/common/files.h"
#include "services/dds_security.h"

namespace phevsim {
namespace {
namespace fs = std::filesystem;
namespace sf = services::security_file;

constexpr const char* kOpenssl = "/usr/bin/openssl";
constexpr const char* kCaDir = "ca";  // inside DIR: the CA's key and books, never copied to a host
constexpr const char* kCaDirEnv = "PHEVSIM_CA_DIR";
constexpr uint32_t kDefaultDays = 365;
constexpr uint32_t kDefaultCaDays = 3650;
constexpr uint32_t kMaxDays = 36500;
constexpr int kSecondsPerDay = 86400;
constexpr mode_t kPrivateDirMode = 0700;
constexpr mode_t kPrivateFileMode = 0600;
constexpr const char* kCurve = "ec_paramgen_curve:prime256v1";  // ECDSA P-256: what PKI-DH signs with

// `openssl ca`'s configuration; $PHEVSIM_CA_DIR names the CA folder, so the folder
// can move. The CRL lives as long as the CA: an expired CRL refuses everybody.
std::string openssl_config(uint32_t ca_days) {
  return "# phevsim security: `openssl ca` books of the phevsim CA (docs/security.md)\n"
         "[ ca ]\ndefault_ca = phevsim_ca\n"
         "[ phevsim_ca ]\ndir = $ENV::" +
         std::string(kCaDirEnv) +
         "\ndatabase = $dir/index.txt\nserial = $dir/serial\ncrlnumber = $dir/crlnumber\n"
         "new_certs_dir = $dir/issued\ncertificate = $dir/ca.pem\nprivate_key = $dir/ca.key\n"
         "default_md = sha256\ndefault_crl_days = " +
         std::to_string(ca_days) +
         "\npolicy = phevsim_policy\nunique_subject = no\nx509_extensions = identity_ext\ncopy_extensions = none\n"
         "[ phevsim_policy ]\ncommonName = supplied\n"
         "[ identity_ext ]\nbasicConstraints = critical, CA:FALSE\nkeyUsage = critical, digitalSignature, "
         "keyAgreement\nsubjectKeyIdentifier = hash\nauthorityKeyIdentifier = keyid\n"
         "[ req ]\ndistinguished_name = req_dn\nprompt = no\n[ req_dn ]\nCN = phevsim\n"
         "[ ca_ext ]\nbasicConstraints = critical, CA:TRUE\nkeyUsage = critical, keyCertSign, cRLSign, "
         "digitalSignature\nsubjectKeyIdentifier = hash\n";
}

void openssl(const std::vector<std::string>& args, const std::string& what) {
  std::vector<std::string> argv{kOpenssl};
  argv.insert(argv.end(), args.begin(), args.end());
  if (run_child(argv, true, "security") != 0) {
    std::string line;
    for (const auto& a : argv) line += a + " ";
    throw Error(ErrorCode::kRuntime, "security: " + what + " failed: `" + line + "`");
  }
}

std::string read_whole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kIo, path + ": cannot read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void copy_file(const std::string& from, const std::string& to) { write_file_atomically(to, read_whole(from)); }

void make_private_dir(const std::string& path) {
  if (::mkdir(path.c_str(), kPrivateDirMode) != 0 && errno != EEXIST)
    throw Error(ErrorCode::kIo, path + ": cannot create folder");
}

// UTC "YYYY-MM-DDTHH:MM:SS" `days` from now (the permissions' validity format).
std::string utc_date(uint32_t days) {
  const std::time_t t = std::time(nullptr) + static_cast<std::time_t>(days) * kSecondsPerDay;
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &tm);
  return text;
}

void check_name(const std::string& name, const char* what) {
  const bool ok =
      !name.empty() && name != kCaDir &&
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") == std::string::npos;
  if (!ok)
    throw Error(ErrorCode::kConfig,
                std::string("security: ") + what + " '" + name + "': letters, digits, '-' and '_' only (and not 'ca')");
}

// The CA of DIR: its folder set for `openssl ca` (the config reads $PHEVSIM_CA_DIR).
std::string ca_dir_of(const std::string& dir) {
  const std::string ca = dir + "/" + kCaDir;
  if (!file_exists(ca + "/ca.key"))
    throw Error(ErrorCode::kConfig, ca + "/ca.key: missing: not a directory of `phevsim security init`");
  ::setenv(kCaDirEnv, ca.c_str(), 1);
  return ca;
}

// One identity: key (0600), certificate CN=SUBJECT signed by the CA, permissions of
// `role` signed by the CA, in `identity_dir` (made here).
void issue_identity(const std::string& ca, const std::string& identity_dir, const std::string& subject,
                    const std::string& role, uint32_t days) {
  make_private_dir(identity_dir);
  const std::string key = identity_dir + "/" + sf::kPrivateKey, csr = identity_dir + "/request.csr";
  openssl({"genpkey", "-algorithm", "EC", "-pkeyopt", kCurve, "-out", key}, "the key of " + subject);
  ::chmod(key.c_str(), kPrivateFileMode);
  openssl({"req", "-new", "-config", ca + "/openssl.cnf", "-key", key, "-subj", "/CN=" + subject, "-out", csr},
          "the certificate request of " + subject);
  openssl({"ca", "-batch", "-notext", "-config", ca + "/openssl.cnf", "-days", std::to_string(days), "-in", csr, "-out",
           identity_dir + "/" + sf::kCertificate},
          "signing the certificate of " + subject);
  std::remove(csr.c_str());
  const std::string xml = ca + "/documents/" + subject + ".permissions.xml";
  write_file_atomically(
      xml, services::permissions_xml("CN=" + subject, services::role_permissions(role), utc_date(0), utc_date(days)));
  openssl({"smime", "-sign", "-text", "-in", xml, "-out", identity_dir + "/" + sf::kPermissions, "-signer",
           ca + "/ca.pem", "-inkey", ca + "/ca.key"},
          "signing the permissions of " + subject);
}

// The runtime directories of DIR: DIR itself (no hosts) or DIR/HOST for each host.
std::vector<std::string> runtime_dirs(const std::string& dir) {
  if (file_exists(dir + "/" + sf::kCa)) return {dir};
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_directory() && file_exists(e.path().string() + "/" + sf::kCa)) out.push_back(e.path().string());
  }
  return out;
}

// The CA's current revocation list, copied into every runtime directory.
void publish_crl(const std::string& dir, const std::string& ca) {
  openssl({"ca", "-gencrl", "-config", ca + "/openssl.cnf", "-out", ca + "/" + sf::kCrl}, "the revocation list");
  for (const std::string& rt : runtime_dirs(dir)) copy_file(ca + "/" + sf::kCrl, rt + "/" + sf::kCrl);
}

std::vector<std::string> split_list(const std::vector<std::string>& items) {
  std::vector<std::string> out;
  for (const std::string& item : items) {
    std::stringstream s(item);
    for (std::string one; std::getline(s, one, ',');) {
      if (!one.empty()) out.push_back(one);
    }
  }
  return out;
}

struct InitRequest {
  std::string dir;
  std::vector<std::string> roles, hosts;
  uint32_t days = kDefaultDays;
  uint32_t ca_days = kDefaultCaDays;
};

void init(const InitRequest& r) {
  const std::string dir = absolute_normal_path(r.dir);
  if (fs::exists(dir)) throw Error(ErrorCode::kConfig, dir + ": exists; `security init` makes a new directory");
  std::vector<std::string> roles = split_list(r.roles);
  if (roles.empty()) {
    for (const auto& role : services::security_roles()) roles.push_back(role.role);
  }
  for (const std::string& role : roles) services::role_permissions(role);
  const std::vector<std::string> hosts = split_list(r.hosts);
  for (const std::string& h : hosts) check_name(h, "host");
  if (::access(kOpenssl, X_OK) != 0)
    throw Error(ErrorCode::kConfig, std::string("security: ") + kOpenssl + " not found (apt-get install openssl)");
  make_directories(fs::path(dir).parent_path().string());
  // Everything is made in a private folder beside DIR and renamed to DIR at the end:
  // DIR is whole or absent.
  const std::string partial = dir + ".partial-" + std::to_string(::getpid());
  try {
    make_private_dir(partial);
    const std::string ca = partial + "/" + kCaDir;
    make_private_dir(ca);
    make_private_dir(ca + "/issued");
    make_private_dir(ca + "/documents");
    write_file_atomically(ca + "/openssl.cnf", openssl_config(r.ca_days));
    write_file_atomically(ca + "/index.txt", "");
    write_file_atomically(ca + "/serial", "1000\n");
    write_file_atomically(ca + "/crlnumber", "1000\n");
    ::setenv(kCaDirEnv, ca.c_str(), 1);
    openssl({"genpkey", "-algorithm", "EC", "-pkeyopt", kCurve, "-out", ca + "/ca.key"}, "the CA key");
    ::chmod((ca + "/ca.key").c_str(), kPrivateFileMode);
    openssl({"req", "-new", "-x509", "-config", ca + "/openssl.cnf", "-extensions", "ca_ext", "-key", ca + "/ca.key",
             "-subj", "/CN=phevsim CA " + fs::path(dir).filename().string(), "-days", std::to_string(r.ca_days), "-out",
             ca + "/ca.pem"},
            "the CA certificate");
    write_file_atomically(ca + "/governance.xml", services::governance_xml());
    openssl({"smime", "-sign", "-text", "-in", ca + "/governance.xml", "-out", ca + "/" + sf::kGovernance, "-signer",
             ca + "/ca.pem", "-inkey", ca + "/ca.key"},
            "signing the governance");
    const std::vector<std::string> places = hosts.empty() ? std::vector<std::string>{""} : hosts;
    for (const std::string& host : places) {
      const std::string rt = host.empty() ? partial : partial + "/" + host;
      if (!host.empty()) make_private_dir(rt);
      copy_file(ca + "/ca.pem", rt + "/" + sf::kCa);
      copy_file(ca + "/" + sf::kGovernance, rt + "/" + sf::kGovernance);
      for (const std::string& role : roles) {
        issue_identity(ca, rt + "/" + role, host.empty() ? role : role + "." + host, role, r.days);
      }
    }
    publish_crl(partial, ca);
    if (std::rename(partial.c_str(), dir.c_str()) != 0) throw Error(ErrorCode::kIo, dir + ": cannot rename into place");
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(partial, ignored);
    throw;
  }
  std::cout << "security: " << dir << ": CA, governance, " << roles.size() << " identit"
            << (roles.size() == 1 ? "y" : "ies")
            << (hosts.empty() ? "" : " on each of " + std::to_string(hosts.size()) + " hosts")
            << "; use it with PHEVSIM_DDS_SECURITY=" << (hosts.empty() ? dir : dir + "/HOST") << " (keep " << dir
            << "/ca/ off the hosts)\n";
}

// The identity folders NAME names inside DIR: an identity (ROLE, HOST/ROLE) or a host
// (every identity in it).
std::vector<std::string> identities_named(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name;
  if (name.empty() || name.find("..") != std::string::npos || name.rfind(kCaDir, 0) == 0 || !fs::is_directory(path))
    throw Error(ErrorCode::kConfig, path + ": no identity or host of " + dir);
  if (file_exists(path + "/" + sf::kCertificate)) return {path};
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(path)) {
    if (e.is_directory() && file_exists(e.path().string() + "/" + sf::kCertificate)) out.push_back(e.path().string());
  }
  if (out.empty()) throw Error(ErrorCode::kConfig, path + ": holds no identity");
  return out;
}

// CN of the certificate of an identity folder: its role (and host) from the folder.
struct IdentityName {
  std::string role, subject;
};
IdentityName identity_name(const std::string& dir, const std::string& identity_dir) {
  const fs::path rel = fs::path(identity_dir).lexically_relative(dir);
  const std::string role = rel.filename().string();
  const std::string host = rel.has_parent_path() ? rel.parent_path().string() : "";
  return {role, host.empty() ? role : role + "." + host};
}

void renew_or_revoke(const std::string& raw_dir, const std::string& name, bool renew, uint32_t days) {
  const std::string dir = absolute_normal_path(raw_dir);
  const std::string ca = ca_dir_of(dir);
  const std::vector<std::string> identities = identities_named(dir, name);
  auto revoke = [&](const std::string& id) {
    openssl({"ca", "-config", ca + "/openssl.cnf", "-revoke", id + "/" + sf::kCertificate}, "revoking " + id);
  };
  if (renew) {
    // The new identity first, then the old one revoked and replaced: a failure leaves
    // the old identity working.
    for (const std::string& id : identities) {
      const IdentityName n = identity_name(dir, id);
      const std::string fresh = id + ".new-" + std::to_string(::getpid());
      try {
        issue_identity(ca, fresh, n.subject, n.role, days);
      } catch (...) {
        std::error_code ignored;
        fs::remove_all(fresh, ignored);
        throw;
      }
      revoke(id);
      fs::remove_all(id);
      fs::rename(fresh, id);
    }
  } else {
    for (const std::string& id : identities) revoke(id);
    fs::remove_all(dir + "/" + name);
  }
  publish_crl(dir, ca);
  std::cout << "security: " << (renew ? "renewed " : "revoked ") << identities.size() << " identit"
            << (identities.size() == 1 ? "y" : "ies") << " of " << dir << "/" << name << "; copy " << sf::kCrl
            << (renew ? " and the new identities" : "") << " to every host (docs/security.md)\n";
}
}  // namespace

std::string security_usage() {
  return "usage: phevsim security init DIR [--roles R,...] [--hosts H,...] [--days N] [--ca-days N]\n"
         "       phevsim security renew DIR NAME [--days N]\n"
         "       phevsim security revoke DIR NAME\n"
         "\n"
         "DDS Security for the services and farms (docs/security.md), made with openssl:\n"
         "  init    a private CA (DIR/ca/, keep it off the hosts), the governance (discovery,\n"
         "          liveliness and data encrypted; no unauthenticated participant) and one\n"
         "          identity per role: key (0600), certificate and permissions (least\n"
         "          privilege), all signed by the CA. With --hosts, DIR/HOST/ holds the\n"
         "          identities of each host: copy it there. DIR must not exist; it is\n"
         "          written whole or not at all.\n"
         "  renew   new keys and certificates for NAME (ROLE, HOST or HOST/ROLE); the old\n"
         "          certificates are revoked\n"
         "  revoke  revokes NAME's certificates (DIR/ca/crl.pem, copied into every host's\n"
         "          folder) and deletes its folder\n"
         "Then PHEVSIM_DDS_SECURITY=DIR (or DIR/HOST), or --security on every DDS command.\n"
         "\n"
         "options:\n"
         "  --roles R,...   orchestrator, plant, controller, logger, worker, monitor, dashboard\n"
         "                  (default: all)\n"
         "  --hosts H,...   one folder of identities per host (default: none, DIR itself)\n"
         "  --days N        validity of identities and permissions (default 365)\n"
         "  --ca-days N     validity of the CA and its revocation list (default 3650)\n"
         "  -h, --help      this text\n"
         "\n" +
         exit_status_lines({ExitStatus::kOk, ExitStatus::kConfig, ExitStatus::kIo, ExitStatus::kRunFailed});
}

int security_command(const std::vector<std::string>& args) {
  CLI::App app;
  InitRequest init_request;
  std::string action, name;
  uint32_t days = kDefaultDays;
  app.add_option("ACTION", action)->required()->check(CLI::IsMember({"init", "renew", "revoke"}));
  app.add_option("DIR", init_request.dir)->required();
  app.add_option("NAME", name);
  app.add_option("--roles", init_request.roles);
  app.add_option("--hosts", init_request.hosts);
  app.add_option("--days", days)->check(whole_number_in(1, kMaxDays));
  app.add_option("--ca-days", init_request.ca_days)->check(whole_number_in(1, kMaxDays));
  if (!parse_command_line(app, args, "security", security_usage())) return exit_code(ExitStatus::kOk);
  if (action == "init") {
    if (!name.empty()) throw Error(ErrorCode::kConfig, "security init: unexpected argument '" + name + "'");
    init_request.days = days;
    init(init_request);
  } else {
    if (name.empty())
      throw Error(ErrorCode::kConfig, "security " + action + ": NAME missing; see 'phevsim security --help'");
    renew_or_revoke(init_request.dir, name, action == "renew", days);
  }
  return exit_code(ExitStatus::kOk);
}

}  // namespace phevsim
