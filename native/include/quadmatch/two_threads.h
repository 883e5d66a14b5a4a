// Work split over this machine's two cores: part 1 on a helper thread, part 0 in the caller.
#pragma once
#include <exception>
#include <thread>

namespace quadmatch {

/// Runs work(0) here and work(1) on a second thread, and returns when both are done. An exception
/// from either part is rethrown here once both have finished (the caller's first): the helper is
/// always joined, never left running.
template <class Work>
void onTwoThreads(Work&& work) {
  std::exception_ptr helperError;
  std::thread helper([&] {
    try {
      work(1);
    } catch (...) {
      helperError = std::current_exception();
    }
  });
  try {
    work(0);
  } catch (...) {
    helper.join();
    throw;
  }
  helper.join();
  if (helperError) std::rethrow_exception(helperError);
}

}  // namespace quadmatch
