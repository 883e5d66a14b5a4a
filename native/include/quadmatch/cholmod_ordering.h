// Fill-reducing ordering for the CHOLMOD factorizations of the field and parameterization stages.
#pragma once
#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <cholmod.h>

#include "quadmatch/serial_openmp.h"

namespace quadmatch {

/// AMD only. CHOLMOD's default also tries METIS when AMD's fill looks high; on our meshes METIS
/// saves 0.1-0.2 s of factorization at 100k unknowns but its analysis costs 0.5 s against AMD's 0.1 s.
inline void useAmdOrdering(cholmod_common& common) {
  common.nmethods = 1;
  common.method[0].ordering = CHOLMOD_AMD;
}

/// Solves A x = b for a symmetric positive definite A (its lower triangle is read) with CHOLMOD's
/// supernodal Cholesky; false when the factorization fails.
inline bool solveSymmetricPositive(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) {
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver;
  useAmdOrdering(solver.cholmod());
  {
    const SerialOpenMPRegions serial;
    solver.compute(A);
  }
  if (solver.info() != Eigen::Success) return false;
  x = solver.solve(b);
  return true;
}

}  // namespace quadmatch
