// A library whose debug check fails, as Debian's COIN-OR libraries are built with their assertions
// on. Preloaded (LD_PRELOAD) into the CLI or into Python with the module, it fails where
// QUADMATCH_ASSERT_PROBE says:
// - "cbc": in CBC's search (it takes the place of CbcMain1, which it calls otherwise);
// - "cbc-once": in the process's first CBC search only;
// - "clp": in the linear relaxation's first simplex (OsiClpSolverInterface::initialSolve);
// - anything else: as it is loaded.
#undef NDEBUG
#include <dlfcn.h>

#include <atomic>
#include <cassert>
#include <cstdlib>
#include <cstring>

#include "CbcSolver.hpp"
#include "OsiClpSolverInterface.hpp"

namespace {

bool failAt(const char* where) {
  const char* probe = std::getenv("QUADMATCH_ASSERT_PROBE");
  return probe && std::strcmp(probe, where) == 0;
}

/// The definition the probe takes the place of: the next one in the lookup order (the probe is
/// linked to its library, so that it is loaded with the probe, in the global scope).
template <class Function>
Function next(const char* symbol) {
  void* found = dlsym(RTLD_NEXT, symbol);
  if (!found) std::abort();
  return reinterpret_cast<Function>(found);
}

using RealCbcMain1 = int (*)(int, const char**, CbcModel&, int (*)(CbcModel*, int), CbcSolverUsefulData&);
using RealInitialSolve = void (*)(OsiClpSolverInterface*);
RealCbcMain1 realCbcMain1 = nullptr;
RealInitialSolve realInitialSolve = nullptr;

// (Found as the probe is loaded, not in function-local statics: a check failing inside one's
// initialization, left by a jump, would leave its guard taken and the next call waiting forever.)
struct OnLoad {
  OnLoad() {
    const char* probe = std::getenv("QUADMATCH_ASSERT_PROBE");
    if (probe && !failAt("cbc") && !failAt("cbc-once") && !failAt("clp")) assert(!"the probe's check");
    realCbcMain1 = next<RealCbcMain1>("_Z8CbcMain1iPPKcR8CbcModelPFiPS2_iER19CbcSolverUsefulData");
    realInitialSolve = next<RealInitialSolve>("_ZN21OsiClpSolverInterface12initialSolveEv");
  }
} onLoad;

}  // namespace

int CbcMain1(int argc, const char* argv[], CbcModel& model, int callBack(CbcModel*, int), CbcSolverUsefulData& data) {
  static std::atomic<int> searches{0};
  const bool first = searches.fetch_add(1) == 0;
  assert(!failAt("cbc") && "the probe's check in CBC's search");
  assert(!(failAt("cbc-once") && first) && "the probe's check in CBC's first search");
  return realCbcMain1(argc, argv, model, callBack, data);
}

void OsiClpSolverInterface::initialSolve() {
  assert(!failAt("clp") && "the probe's check in the relaxation's simplex");
  realInitialSolve(this);
}
