// Progress reporting and cooperative cancellation, passed to every stage.
#pragma once
#include <atomic>
#include <functional>
#include <string>

#include "quadmatch/errors.h"

namespace quadmatch {

struct Context {
  /// Called with the stage name and the fraction of the whole run done (0..1). May be empty.
  std::function<void(const std::string& stage, double fraction)> progress;
  /// Set from another thread to cancel; stages poll it through checkCancelled(). May be null.
  const std::atomic<bool>* cancel = nullptr;

  void checkCancelled() const {
    if (cancel && cancel->load(std::memory_order_relaxed)) throw CancelledError();
  }
  void report(const std::string& stage, double fraction) const {
    checkCancelled();
    if (progress) progress(stage, fraction);
  }
};

}  // namespace quadmatch
