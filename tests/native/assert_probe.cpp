// A library whose debug check fails as it is loaded, when QUADMATCH_ASSERT_PROBE is set: preloaded
// into the CLI (LD_PRELOAD), it stands for Debian's COIN-OR libraries, built with their assertions on.
#undef NDEBUG
#include <cassert>
#include <cstdlib>

namespace {
struct FailOnLoad {
  FailOnLoad() {
    if (std::getenv("QUADMATCH_ASSERT_PROBE")) assert(!"the probe's check");
  }
} failOnLoad;
}  // namespace
