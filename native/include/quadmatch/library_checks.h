// Calls into the solver libraries that survive a failed check inside them. Debian builds COIN-OR
// with its assertions on; one that fails calls abort(), which in Blender would end Blender and the
// user's session with it. A guarded call is left instead, and the caller goes on without its result.
#pragma once

#include <functional>
#include <string>

namespace quadmatch {

/// Runs `call`, a call into a solver library, and returns "" when it returns. When a check inside
/// the library fails while it runs (glibc's __assert_fail calls abort(), whose SIGABRT is caught on
/// this thread; or the CLI's own __assert_fail calls leaveGuardedCall), the call is left where it
/// stands and what failed is returned. Its frames are then dropped without unwinding: what they
/// allocated is leaked, and the library objects the call worked on must not be used again. Guarded
/// calls nest and run on any number of threads; SIGABRT outside them does what it did before.
std::string callGuardingLibraryChecks(const std::function<void()>& call);

/// For an __assert_fail that takes the place of glibc's (the CLI's): leaves this thread's innermost
/// guarded call, which returns `what`. Returns only when the thread is in none.
void leaveGuardedCall(const char* what) noexcept;

}  // namespace quadmatch
