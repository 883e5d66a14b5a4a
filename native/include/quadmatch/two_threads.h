// Work split over this machine's two cores: part 1 on a helper thread, part 0 in the caller.
#pragma once
#include <exception>
#include <system_error>
#include <thread>

namespace quadmatch {

/// Runs work(0) here and work(1) on a second thread, and returns when both are done. An exception
/// from either part is rethrown here once both have finished (the caller's first): the helper is
/// always joined, never left running. Where no thread can be started (a process at its thread or
/// address-space limit: "Resource temporarily unavailable"), both parts run here, one after the other.
template <class Work>
void onTwoThreads(Work&& work) {
  std::exception_ptr helperError;
  std::thread helper;
  try {
    helper = std::thread([&] {
      try {
        work(1);
      } catch (...) {
        helperError = std::current_exception();
      }
    });
  } catch (const std::system_error&) {
    work(0);
    work(1);
    return;
  }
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
