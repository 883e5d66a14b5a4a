#include "quadmatch/library_checks.h"

#include <setjmp.h>
#include <signal.h>

#include <atomic>
#include <cstring>
#include <mutex>

namespace quadmatch {
namespace {

// The innermost guarded call's landing point on this thread. Initial-exec: the handler reads it, and
// a dynamic TLS block (the Python module is loaded with dlopen) could be allocated on its first
// read, with malloc, inside the signal handler.
__attribute__((tls_model("initial-exec"))) thread_local sigjmp_buf* innermostJump = nullptr;
// What failed, for the guarded call left (static storage: a local changed before the jump back
// would be indeterminate after it).
__attribute__((tls_model("initial-exec"))) thread_local char failedCheck[512];
std::atomic<int> guardedCalls{0};
std::mutex handlerMutex;
struct sigaction previousAction;  // what SIGABRT did before ours (under handlerMutex)

extern "C" void leaveOnAbort(int signal, siginfo_t*, void*) {
  if (guardedCalls.load() > 0 && innermostJump) siglongjmp(*innermostJump, 1);
  // Not in a guarded call: what SIGABRT did before (abort() raises it once more if this returns).
  struct sigaction previous = previousAction;
  sigaction(SIGABRT, &previous, nullptr);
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
  sigaction(SIGABRT, &ours, &previousAction);
}

void setFailedCheck(const char* what) {
  std::strncpy(failedCheck, what, sizeof(failedCheck) - 1);
  failedCheck[sizeof(failedCheck) - 1] = '\0';
}

}  // namespace

std::string callGuardingLibraryChecks(const std::function<void()>& call) {
  installHandler();
  setFailedCheck("its message is on the standard error");  // (glibc's __assert_fail wrote it there)
  sigjmp_buf jump;
  // Left on every way out: a return, an exception, or the jump back, which lands in this frame.
  struct Entered {
    sigjmp_buf* outer = innermostJump;
    Entered() { ++guardedCalls; }
    ~Entered() {
      innermostJump = outer;
      --guardedCalls;
    }
  } entered;
  if (sigsetjmp(jump, 1) != 0) return failedCheck;
  innermostJump = &jump;
  call();
  return "";
}

void leaveGuardedCall(const char* what) noexcept {
  if (!innermostJump) return;
  setFailedCheck(what);
  siglongjmp(*innermostJump, 1);
}

}  // namespace quadmatch
