// Fill-reducing ordering for the CHOLMOD factorizations of the field and parameterization stages.
#pragma once
#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <cholmod.h>
#include <new>
#include <vector>

#include "quadmatch/errors.h"
#include "quadmatch/serial_openmp.h"

namespace quadmatch {

/// AMD only. CHOLMOD's default also tries METIS when AMD's fill looks high; on our meshes METIS
/// saves 0.1-0.2 s of factorization at 100k unknowns but its analysis costs 0.5 s against AMD's 0.1 s.
inline void useAmdOrdering(cholmod_common& common) {
  common.nmethods = 1;
  common.method[0].ordering = CHOLMOD_AMD;
}

/// Fill-reducing orderings kept by the pattern of the lower triangle they were made for. The field
/// stage factorizes several matrices of one pattern (on the vertices: the smoothing flow and the
/// spike diffusion; on the faces: the copy's field, its turned target and the surface's field), and
/// the analysis is 0.035-0.05 s of each at 112k triangles. The same ordering gives the same factor.
class OrderingCache {
 public:
  /// The ordering made for A's lower pattern, or null.
  template <typename Scalar>
  const std::vector<int>* find(const Eigen::SparseMatrix<Scalar>& A) const {
    const Pattern p = lowerPattern(A);
    for (const Entry& e : entries_)
      if (e.pattern.columnStart == p.columnStart && e.pattern.rows == p.rows) return &e.ordering;
    return nullptr;
  }
  template <typename Scalar>
  void add(const Eigen::SparseMatrix<Scalar>& A, const int* ordering) {
    entries_.push_back({lowerPattern(A), std::vector<int>(ordering, ordering + A.rows())});
  }

 private:
  struct Pattern {
    std::vector<int> columnStart, rows;
  };
  struct Entry {
    Pattern pattern;
    std::vector<int> ordering;
  };
  template <typename Scalar>
  static Pattern lowerPattern(const Eigen::SparseMatrix<Scalar>& A) {
    Pattern p;
    p.columnStart.reserve(A.cols() + 1);
    p.rows.reserve(A.nonZeros());
    for (int c = 0; c < A.outerSize(); ++c) {
      p.columnStart.push_back(int(p.rows.size()));
      for (typename Eigen::SparseMatrix<Scalar>::InnerIterator it(A, c); it; ++it)
        if (it.row() >= c) p.rows.push_back(int(it.row()));
    }
    p.columnStart.push_back(int(p.rows.size()));
    return p;
  }
  std::vector<Entry> entries_;
};

/// CHOLMOD out of memory (its common status) as std::bad_alloc, which the callers report as such.
/// Its calls then return null or leave the factor as it was, and Eigen's wrapper read the null factor
/// anyway: 447k triangles under a 600 MB address-space limit crashed (a segmentation fault).
inline void throwIfOutOfMemory(const cholmod_common& common) {
  if (common.status == CHOLMOD_OUT_OF_MEMORY || common.status == CHOLMOD_TOO_LARGE) throw std::bad_alloc();
}

/// CHOLMOD's supernodal Cholesky of the lower triangle with AMD, whose analysis takes the ordering
/// from `orderings` when that has one for the pattern (and leaves its own there otherwise). Unlike
/// Eigen's wrapper it checks what CHOLMOD returns: out of memory throws std::bad_alloc, a failed
/// analysis or solve is info() != Success (the solve: SolverError).
template <typename Scalar>
class CholmodLLT : public Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<Scalar>, Eigen::Lower> {
  using Base = Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<Scalar>, Eigen::Lower>;

 public:
  CholmodLLT() {
    useAmdOrdering(this->cholmod());
    this->cholmod().print = 0;  // its errors are reported by the caller (it printed them on stdout)
  }

  void analyzePattern(const Eigen::SparseMatrix<Scalar>& A, OrderingCache* orderings) {
    const std::vector<int>* given = orderings ? orderings->find(A) : nullptr;
    if (!given) {
      Base::analyzePattern(A);
      throwIfOutOfMemory(this->cholmod());
      if (!this->m_cholmodFactor) {
        this->m_info = Eigen::NumericalIssue;
        this->m_analysisIsOk = false;
        return;
      }
      if (orderings && this->m_cholmodFactor->Perm)
        orderings->add(A, static_cast<const int*>(this->m_cholmodFactor->Perm));
      return;
    }
    if (this->m_cholmodFactor) {
      cholmod_free_factor(&this->m_cholmodFactor, &this->cholmod());
      this->m_cholmodFactor = nullptr;
    }
    cholmod_sparse view = Eigen::viewAsCholmod(A.template selfadjointView<Eigen::Lower>());
    cholmod_common& common = this->cholmod();
    common.method[0].ordering = CHOLMOD_GIVEN;
    this->m_cholmodFactor = cholmod_analyze_p(&view, const_cast<int*>(given->data()), nullptr, 0, &common);
    common.method[0].ordering = CHOLMOD_AMD;
    throwIfOutOfMemory(common);
    this->m_isInitialized = true;
    this->m_info = this->m_cholmodFactor ? Eigen::Success : Eigen::NumericalIssue;
    this->m_analysisIsOk = this->m_cholmodFactor != nullptr;
    this->m_factorizationIsOk = false;
  }
  /// The numeric factorization of a matrix of the analysed pattern (none analysed: info() fails).
  void factorize(const Eigen::SparseMatrix<Scalar>& A) {
    if (!this->m_analysisIsOk || !this->m_cholmodFactor) {
      this->m_info = Eigen::NumericalIssue;
      return;
    }
    Base::factorize(A);
    throwIfOutOfMemory(this->cholmod());
  }
  /// Analysis (see above) and factorization; false when either fails.
  bool compute(const Eigen::SparseMatrix<Scalar>& A, OrderingCache* orderings) {
    const SerialOpenMPRegions serial;
    analyzePattern(A, orderings);
    if (!this->m_analysisIsOk) return false;
    factorize(A);
    return this->info() == Eigen::Success;
  }
  /// x with A x = b for the factorized A (Eigen's solve leaves x as it was when CHOLMOD fails).
  template <typename Rhs>
  Eigen::Matrix<Scalar, Eigen::Dynamic, Rhs::ColsAtCompileTime> solve(const Eigen::MatrixBase<Rhs>& b) {
    Eigen::Matrix<Scalar, Eigen::Dynamic, Rhs::ColsAtCompileTime> x = Base::solve(b);
    throwIfOutOfMemory(this->cholmod());
    if (this->info() != Eigen::Success) throw SolverError("sparse Cholesky: the solve failed");
    return x;
  }
};

/// Solves A x = b for a symmetric positive definite A (its lower triangle is read) with CHOLMOD's
/// supernodal Cholesky; false when the factorization fails.
inline bool solveSymmetricPositive(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                   OrderingCache* orderings = nullptr) {
  CholmodLLT<double> solver;
  if (!solver.compute(A, orderings)) return false;
  x = solver.solve(b);
  return true;
}

}  // namespace quadmatch
