#include "quadmatch/library_checks.h"

#include <setjmp.h>
#include <signal.h>

#include <atomic>
#include <cstring>
#include <mutex>

namespace quadmatch {
namespace {

struct Guard {
  sigjmp_buf jump;
};

// Initial-exec: the handler reads it, and a dynamic TLS block (the Python module is loaded with
// dlopen) could be allocated on its first read, with malloc, inside the signal handler.
__attribute__((tls_model("initial-exec"))) thread_local Guard* innermostGuard = nullptr;
// What failed, for the guarded call left (static storage: a local changed before the jump back
// would be indeterminate after it).
__attribute__((tls_model("initial-exec"))) thread_local char failedCheck[512];
std::atomic<int> guardedCalls{0};
std::mutex handlerMutex;
struct sigaction previousAction;  // what SIGABRT did before ours (under handlerMutex)

extern "C" void leaveOnAbort(int signal, siginfo_t* info, void* context) {
  if (guardedCalls.load() > 0 && innermostGuard) siglongjmp(innermostGuard->jump, 1);
  // Not in a guarded call: what SIGABRT did before (abort() raises it once more if this returns).
  struct sigaction previous = previousAction;
  sigaction(SIGABRT, &previous, nullptr);
  (void)info;
  (void)context;
  raise(signal);
}

/// Our SIGABRT handler, unless it is already there (another handler may have been set since, or
/// ours put back by an abort outside the guarded calls).
void installHandler() {
  std::lock_guard<std::mutex> lock(handlerMutex);
  struct sigaction current;
  if (sigaction(SIGABRT, nullptr, &current) != 0) return;
  if ((current.sa_flags & SA_SIGINFO) && current.sa_sigaction == leaveOnAbort) return;
  struct sigaction ours;
  std::memset(&ours, 0, sizeof(ours));
  ours.sa_sigaction = leaveOnAbort;
  ours.sa_flags = SA_SIGINFO | SA_NODEFER;  // (the jump out restores the signal mask anyway)
  sigemptyset(&ours.sa_mask);
  if (sigaction(SIGABRT, &ours, &previousAction) != 0) return;
}

void setFailedCheck(const char* what) {
  std::strncpy(failedCheck, what, sizeof(failedCheck) - 1);
  failedCheck[sizeof(failedCheck) - 1] = '\0';
}

}  // namespace

std::string callGuardingLibraryChecks(const std::function<void()>& call) {
  installHandler();
  Guard guard;
  setFailedCheck("its message is on the standard error");  // (glibc's __assert_fail wrote it there)
  Guard* const outer = innermostGuard;
  ++guardedCalls;
  if (sigsetjmp(guard.jump, 1) != 0) {
    innermostGuard = outer;
    --guardedCalls;
    return failedCheck;
  }
  innermostGuard = &guard;
  try {
    call();
  } catch (...) {
    innermostGuard = outer;
    --guardedCalls;
    throw;
  }
  innermostGuard = outer;
  --guardedCalls;
  return "";
}

void leaveGuardedCall(const char* what) noexcept {
  if (!innermostGuard) return;
  setFailedCheck(what);
  siglongjmp(innermostGuard->jump, 1);
}

}  // namespace quadmatch
