// Progress reporting and cooperative cancellation, passed to every stage.
#pragma once
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "quadmatch/errors.h"

namespace quadmatch {

/// When the pipeline's remedies (whole runs again, another way, after a layout that is not valid)
/// may still start, and which were not started because that time had passed.
struct RemedyDeadline {
  double windowSeconds = 0;  ///< how long after a run's start its remedies may start
  std::chrono::steady_clock::time_point until;
  std::vector<std::string> notStarted;
};

struct Context {
  /// Called with the stage name and the fraction of the whole run done (0..1). May be empty.
  std::function<void(const std::string& stage, double fraction)> progress;
  /// Set from another thread to cancel; stages poll it through checkCancelled(). May be null.
  const std::atomic<bool>* cancel = nullptr;
  /// Set by runLayout for its remedies, shared by every attempt's context. May be null (no bound).
  std::shared_ptr<RemedyDeadline> remedyDeadline;

  void checkCancelled() const {
    if (cancel && cancel->load(std::memory_order_relaxed)) throw CancelledError();
  }
  void report(const std::string& stage, double fraction) const {
    checkCancelled();
    if (progress) progress(stage, fraction);
  }
  /// The same context for another pass of a stage: its progress names it, "stage (attempt)".
  Context forAttempt(const std::string& attempt) const {
    Context named = *this;
    if (progress)
      named.progress = [inner = progress, attempt](const std::string& stage, double fraction) {
        inner(stage + " (" + attempt + ")", fraction);
      };
    return named;
  }
};

/// Where a stage's time went: end("name") closes the step that began at the previous end() (or at
/// construction) and appends its seconds to `steps`.
using StepSeconds = std::vector<std::pair<std::string, double>>;
class StepTimer {
 public:
  explicit StepTimer(StepSeconds& steps) : steps_(steps) {}
  void end(const char* name) {
    const auto now = std::chrono::steady_clock::now();
    steps_.emplace_back(name, std::chrono::duration<double>(now - start_).count());
    start_ = now;
  }

 private:
  StepSeconds& steps_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace quadmatch
