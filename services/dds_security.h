// DDS Security (docs/security.md): Fast DDS' built-in plugins (builtin.PKI-DH
// authentication, builtin.Access-Permissions access control, builtin.AES-GCM-GMAC
// cryptography) for every participant, switched on by $PHEVSIM_DDS_SECURITY (or the
// `--security DIR` flag of every DDS command, which sets it) and applied by
// create_participant (services/dds_setup.h, the one place of participants).
//
// A security directory (what $PHEVSIM_DDS_SECURITY names; `phevsim security init`
// writes it) holds
//   ca.pem           the private CA: identity CA and permissions CA
//   governance.p7s   the domain rules, S/MIME-signed by the CA
//   crl.pem          the CA's revocation list (optional)
//   ROLE/cert.pem, ROLE/key.pem (0600), ROLE/permissions.p7s   one identity per role
// A participant uses the identity of its role (from its name, below) unless
// $PHEVSIM_DDS_IDENTITY names another one of the directory.
//
// Before the participant is made, every file is checked with libcrypto (present,
// readable, certificates valid now, issued by ca.pem, not revoked, key matching the
// certificate, documents signed by the CA): a missing, expired, revoked or wrong-CA
// file is Error(kConfig) naming the file (exit status 2). A participant Fast DDS
// refuses to create with security on is Error(kConfig) too, never a plain one.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <string>
#include <vector>

namespace CLI {
class App;
}  // namespace CLI

namespace phevsim::services {

constexpr const char* kSecurityEnv = "PHEVSIM_DDS_SECURITY";
constexpr const char* kIdentityEnv = "PHEVSIM_DDS_IDENTITY";

// File names inside a security directory.
namespace security_file {
constexpr const char* kCa = "ca.pem";
constexpr const char* kGovernance = "governance.p7s";
constexpr const char* kCrl = "crl.pem";
constexpr const char* kCertificate = "cert.pem";
constexpr const char* kPrivateKey = "key.pem";
constexpr const char* kPermissions = "permissions.p7s";
}  // namespace security_file

// What one role may publish and subscribe to (least privilege, docs/security.md): the
// topics of services/dds_setup.h its processes write and read, nothing else.
struct RolePermissions {
  std::string role;
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};
// orchestrator (`phevsim run` and `phevsim farm`), plant, controller, logger, worker,
// monitor, dashboard (a read-only watcher like the monitor).
const std::vector<RolePermissions>& security_roles();
// The entry of `role`; throws Error(kConfig) listing the roles when there is none.
const RolePermissions& role_permissions(const std::string& role);

// The identity a participant named `participant_name` (participant_name(role, group))
// uses: its role, with `farm.TAG` -> orchestrator, `logger.TAG` -> logger,
// `worker:NAME` -> worker; "" when the name is not a phevsim one.
std::string identity_of_participant(const std::string& participant_name);

// The files of one identity of a security directory (absolute paths).
struct SecurityFiles {
  std::string dir;
  std::string identity;
  std::string ca, governance, crl, certificate, private_key, permissions;  // crl: "" when absent
};
SecurityFiles security_files(const std::string& dir, const std::string& identity);

// The checks above; throws Error(kConfig) "FILE: what is wrong".
void check_security_files(const SecurityFiles& files);

// The plugin properties of `files` added to `qos`.
void apply_security(const SecurityFiles& files, eprosima::fastdds::dds::DomainParticipantQos& qos);

// $PHEVSIM_DDS_SECURITY, "" when unset.
std::string security_dir_from_env();
// For the `--security DIR` flag: DIR made absolute and exported as $PHEVSIM_DDS_SECURITY
// (children of `run` and `farm` inherit it). Throws Error(kConfig) when DIR is no
// directory. Nothing when `dir` is empty.
void set_security_dir(const std::string& dir);
// Declares `--security DIR` on `app` (set_security_dir when given), and its help line.
void add_security_option(CLI::App& app);
constexpr const char* kSecurityOptionHelp =
    "  --security DIR  DDS Security with the identities of DIR (`phevsim security init`;\n"
    "                  default: $PHEVSIM_DDS_SECURITY, else none; docs/security.md)\n";

// The documents `phevsim security init` signs. Dates are "YYYY-MM-DDTHH:MM:SS" (UTC).
std::string governance_xml();
std::string permissions_xml(const std::string& subject_name, const RolePermissions& role, const std::string& not_before,
                            const std::string& not_after);

}  // namespace phevsim::services
