// `phevsim security init|renew|revoke`: the private CA, the identities, the governance
// and the permissions documents of DDS Security (docs/security.md,
// services/dds_security.h). Every key and signature is made by Debian's `openssl`
// program; nothing here is cryptography of its own.
#pragma once

#include <string>
#include <vector>

namespace phevsim {

// The args after `phevsim security`. Returns the exit status; throws Error.
int security_command(const std::vector<std::string>& args);
std::string security_usage();

}  // namespace phevsim
