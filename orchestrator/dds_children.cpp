#include "orchestrator/dds_children.h"

#include <poll.h>
#include <sys/syscall.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>

#include "plant/error.h"
#include "services/shm_cleanup.h"

namespace phevsim {
namespace {
volatile std::sig_atomic_t g_interrupted = 0;
void on_interrupt(int) { g_interrupted = 1; }

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) return "was killed by signal " + std::to_string(WTERMSIG(status));
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  return "ended";
}
}  // namespace

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &action, nullptr);
}

bool interrupted() { return g_interrupted != 0; }

ServiceProcesses::ServiceProcesses(int domain_id, const std::string& group, const std::string& exe) {
  shm_before_ = services::fastdds_shm_files();
  const std::string binary = exe.empty() ? "/proc/self/exe" : exe;
  const std::string domain = std::to_string(domain_id);
  const pid_t parent = ::getpid();
  for (const char* role : {"plant", "controller", "logger"}) {
    const pid_t pid = ::fork();
    if (pid < 0) {
      stop();
      throw Error(ErrorCode::kRuntime, std::string("cannot start the ") + role + ": " + std::strerror(errno));
    }
    if (pid == 0) {
      // The child: die with the parent, then become `phevsim ROLE`.
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(1);
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      const char* argv[] = {"phevsim", role, "--domain", domain.c_str(), "--group", group.c_str(), nullptr};
      ::execv(binary.c_str(), const_cast<char* const*>(argv));
      ::_exit(127);
    }
    children_.push_back(Child{role, pid});
  }
}

ServiceProcesses::~ServiceProcesses() { stop(); }

std::vector<pid_t> ServiceProcesses::pids() const {
  std::vector<pid_t> out;
  for (const auto& c : children_) out.push_back(c.pid);
  return out;
}

std::string ServiceProcesses::lost() {
  for (auto& c : children_) {
    if (c.reaped) return c.role + " (pid " + std::to_string(c.pid) + ") " + describe_exit(c.status);
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.reaped = true;
      c.status = status;
      return c.role + " (pid " + std::to_string(c.pid) + ") " + describe_exit(status);
    }
  }
  return "";
}

void ServiceProcesses::stop() {
  if (stopped_) return;
  stopped_ = true;
  // pidfds let us wait for the exits with a deadline and no sleeping.
  std::vector<pollfd> fds;
  for (auto& c : children_) {
    if (c.reaped) continue;
    const int fd = static_cast<int>(::syscall(SYS_pidfd_open, c.pid, 0));
    ::kill(c.pid, SIGTERM);
    if (fd >= 0) fds.push_back(pollfd{fd, POLLIN, 0});
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kChildStopGrace_ms);
  for (auto& p : fds) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() > 0) ::poll(&p, 1, static_cast<int>(left.count()));
    ::close(p.fd);
  }
  for (auto& c : children_) {
    if (c.reaped) continue;
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) != c.pid) {
      ::kill(c.pid, SIGKILL);
      ::waitpid(c.pid, &status, 0);
    }
    c.reaped = true;
    c.status = status;
  }
  services::remove_zombie_shm_files(shm_before_);
}

}  // namespace phevsim
