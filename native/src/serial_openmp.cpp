// CHOLMOD's OpenMP parallel regions run in the calling thread.
//
// Debian's libcholmod 3 opens an OpenMP parallel region for every supernode of a supernodal
// factorization (to clear it, assemble A into it and scatter descendant updates), with the thread
// count fixed at 4 when it was compiled; OMP_NUM_THREADS does not change it. On this 2-core VM
// every region costs libgomp futex calls and thread switches, which made up most of the time:
// at 112k unknowns the parameterization's factorization took 0.55-0.65 s, of which 0.15 s was
// arithmetic; the cross field's 0.5-0.57 s of which 0.2 s. libcholmod is the only library here
// that uses OpenMP, and its regions are static-schedule loops (each thread takes its share by
// omp_get_num_threads(), which is 1 outside a region), so running a region's body once in the
// calling thread gives the same result. The dense kernels inside keep OpenBLAS's own threads.
//
// Every target that links quadmatch_core compiles this file into itself: a definition in the
// program (or in the Python module, when libgomp is not already loaded globally) comes before
// libgomp's in the dynamic linker's search, so libcholmod's calls land here. Inside Blender,
// which loads libgomp itself, libgomp's definition wins and nothing changes.
// QUADMATCH_OPENMP=1 in the environment hands the regions to libgomp as before.
#include <dlfcn.h>

#include <cstdlib>

namespace {

using RegionEntry = void (*)(void (*)(void*), void*, unsigned, unsigned);

RegionEntry libgompRegionEntry() {
  static const RegionEntry entry = std::getenv("QUADMATCH_OPENMP") != nullptr
                                       ? reinterpret_cast<RegionEntry>(dlsym(RTLD_NEXT, "GOMP_parallel"))
                                       : nullptr;
  return entry;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) void GOMP_parallel(void (*body)(void*), void* data,
                                                                     unsigned threads, unsigned flags) {
  if (RegionEntry entry = libgompRegionEntry()) {
    entry(body, data, threads, flags);
    return;
  }
  body(data);
}
