//! Sparse symmetric linear solves on faer's low-level Cholesky: the symbolic factorisation (AMD
//! ordering, supernodal or simplicial chosen by faer) is computed once per sparsity pattern; each
//! numeric factorisation writes into reused buffers.
//!
//! Route: LLᵀ first. A matrix that is not positive definite (faer's `NonPositivePivot`, e.g. a
//! tangent past a buckling point or with strong compression) falls back to LDLᵀ on the same
//! symbolic structure, which handles symmetric indefinite matrices whose leading minors do not
//! vanish. A zero pivot, or a non-finite solution, is reported as [`LinearSolveError::Singular`].

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Why a linear solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum LinearSolveError {
    /// The symbolic analysis failed (out of memory or an invalid pattern).
    Symbolic(String),
    /// The matrix is singular (zero pivot in LDLᵀ at this permuted index) or the solution is not
    /// finite.
    Singular {
        /// Pivot index in the permuted order, when known.
        pivot: Option<usize>,
    },
}

impl std::fmt::Display for LinearSolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearSolveError::Symbolic(s) => write!(f, "symbolic factorisation failed: {s}"),
            LinearSolveError::Singular { pivot: Some(p) } => {
                write!(f, "system matrix is singular (zero pivot {p})")
            }
            LinearSolveError::Singular { pivot: None } => {
                write!(f, "system matrix is singular (non-finite solution)")
            }
        }
    }
}
impl std::error::Error for LinearSolveError {}

/// Which factorisation the last numeric factorisation produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorKind {
    /// Cholesky LLᵀ (the matrix was SPD).
    Llt,
    /// LDLᵀ fallback (symmetric indefinite).
    Ldlt,
}

/// A symmetric sparse solver for one fixed pattern (lower triangle, CSC, sorted rows).
pub struct SymmetricSolver {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    kind: Option<FactorKind>,
}

impl SymmetricSolver {
    /// Analyses the pattern (`col_ptr`, `row_idx`: lower triangle incl. diagonal, CSC).
    pub fn new(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, LinearSolveError> {
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| LinearSolveError::Symbolic(format!("{e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(Self {
            n,
            col_ptr,
            row_idx,
            symbolic,
            l_values,
            mem: MemBuffer::new(req),
            kind: None,
        })
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of stored entries of the lower triangle.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Numeric factorisation of the matrix with these values (same order as `row_idx`).
    pub fn factorize(&mut self, values: &[f64]) -> Result<FactorKind, LinearSolveError> {
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            values,
        );
        self.kind = None;
        let stack = MemStack::new(&mut self.mem);
        let llt = self.symbolic.factorize_numeric_llt(
            &mut self.l_values,
            a,
            Side::Lower,
            LltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        if llt.is_ok() {
            self.kind = Some(FactorKind::Llt);
            return Ok(FactorKind::Llt);
        }
        let stack = MemStack::new(&mut self.mem);
        let ldlt = self.symbolic.factorize_numeric_ldlt(
            &mut self.l_values,
            a,
            Side::Lower,
            LdltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        match ldlt {
            Ok(_) => {
                self.kind = Some(FactorKind::Ldlt);
                Ok(FactorKind::Ldlt)
            }
            Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) => {
                Err(LinearSolveError::Singular { pivot: Some(index) })
            }
        }
    }

    /// Solves A x = b in place with the last factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolveError> {
        let kind = self
            .kind
            .ok_or(LinearSolveError::Singular { pivot: None })?;
        let n = self.n;
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        match kind {
            FactorKind::Llt => LltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack),
            FactorKind::Ldlt => LdltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack),
        }
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearSolveError::Singular { pivot: None })
        }
    }
}
