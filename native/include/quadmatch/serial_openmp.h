// One OpenMP thread for the parallel regions this thread opens while the guard lives.
#pragma once
#include <dlfcn.h>

namespace quadmatch {

/// CHOLMOD opens an OpenMP region per supernode with 4 threads fixed at compile time; where the
/// program's own GOMP_parallel does not replace libgomp's (src/serial_openmp.cpp; e.g. inside
/// Blender, which loads libgomp itself) every region wakes 3 threads on this 2-core machine. With
/// max-active-levels 0 (a per-thread setting in libgomp) the regions run on the calling thread alone:
/// 0.55-0.65 -> 0.36-0.42 s for the parameterization's factorization at 112k triangles. The previous
/// value comes back when the guard ends. Nothing happens when libgomp is not loaded globally.
class SerialOpenMPRegions {
 public:
  SerialOpenMPRegions() {
    set_ = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "omp_set_max_active_levels"));
    auto get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "omp_get_max_active_levels"));
    if (!set_ || !get) {
      set_ = nullptr;
      return;
    }
    previous_ = get();
    set_(0);
  }
  ~SerialOpenMPRegions() {
    if (set_) set_(previous_);
  }
  SerialOpenMPRegions(const SerialOpenMPRegions&) = delete;
  SerialOpenMPRegions& operator=(const SerialOpenMPRegions&) = delete;

 private:
  void (*set_)(int) = nullptr;
  int previous_ = 1;
};

}  // namespace quadmatch
