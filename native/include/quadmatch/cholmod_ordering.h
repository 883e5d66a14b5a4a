// Fill-reducing ordering for the CHOLMOD factorizations of the field and parameterization stages.
#pragma once
#include <cholmod.h>

namespace quadmatch {

/// AMD only. CHOLMOD's default also tries METIS when AMD's fill looks high; on our meshes METIS
/// saves 0.1-0.2 s of factorization at 100k unknowns but its analysis costs 0.5 s against AMD's 0.1 s.
inline void useAmdOrdering(cholmod_common& common) {
  common.nmethods = 1;
  common.method[0].ordering = CHOLMOD_AMD;
}

}  // namespace quadmatch
