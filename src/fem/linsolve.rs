//! Sparse symmetric linear solves on faer's low-level Cholesky: the symbolic factorisation (AMD
//! ordering, supernodal or simplicial chosen by faer) is computed once per sparsity pattern; each
//! numeric factorisation writes into reused buffers. The AMD permutation is applied by a
//! precomputed gather of the values into the permuted pattern (faer's general permutation of a
//! self-adjoint matrix, redone at every factorisation, was 4 % of a coarse-level run), and the
//! factorisation then runs on the permuted matrix with the identity ordering.
//!
//! Route: LLᵀ first. A matrix that is not positive definite (faer's `NonPositivePivot`, e.g. a
//! tangent past a buckling point or with strong compression) falls back to LDLᵀ on the same
//! symbolic structure, which handles symmetric indefinite matrices whose leading minors do not
//! vanish. A zero pivot, or a non-finite solution, is reported as [`LinearSolveError::Singular`].
//!
//! Optional reuse ([`SymmetricSolver::solve_reused`], `solver.reuseIterations`): conjugate
//! gradients on a new matrix of the same pattern, preconditioned with the last Cholesky factor.
//! The caller factorises when they decline.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering, factorize_symbolic_cholesky,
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
    /// The permuted pattern (the triangle `side` says, CSC, sorted rows).
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Entry k of the caller's pattern is entry `slot[k]` of the permuted one.
    slot: Vec<usize>,
    /// Which triangle the permuted pattern stores (the one faer's numeric factorisation reads).
    side: Side,
    /// Elimination order: position i of the permuted system is unknown `fwd[i]`.
    fwd: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    permuted_values: Vec<f64>,
    permuted_rhs: Vec<f64>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    kind: Option<FactorKind>,
    /// Scratch of the preconditioned conjugate gradients (permuted order): x, r, z, p, A p.
    pcg: [Vec<f64>; 5],
    /// The last reuse needed many iterations: factorise at the next solve.
    refactor_next: bool,
}

/// Reuse of an older factorisation as the preconditioner of conjugate gradients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reuse {
    /// Iterations allowed before giving up and factorising (each costs one product with the
    /// matrix and one pair of triangular solves, about a tenth of a factorisation).
    pub max_iterations: usize,
    /// Convergence: the preconditioned residual norm √(rᵀ M⁻¹ r) relative to that of the
    /// right-hand side — with M the old matrix this estimates the energy-norm error of the
    /// solution relative to the solution itself.
    pub tolerance: f64,
}

impl SymmetricSolver {
    /// Analyses the pattern (`col_ptr`, `row_idx`: lower triangle incl. diagonal, CSC).
    pub fn new(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
    ) -> Result<Self, LinearSolveError> {
        let symbolic_error = |e| LinearSolveError::Symbolic(format!("{e:?}"));
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let amd = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(symbolic_error)?;
        let (fwd, inv): (Vec<usize>, Vec<usize>) = match amd.perm() {
            Some(p) => {
                let (f, i) = p.arrays();
                (f.to_vec(), i.to_vec())
            }
            None => ((0..n).collect(), (0..n).collect()),
        };
        // faer's symbolic analysis with the identity ordering reads the upper triangle; its
        // numeric factorisation wants the lower one (supernodal) or the upper one (simplicial).
        let (u_col_ptr, u_row_idx, _) = permuted_pattern(&col_ptr, &row_idx, &inv, true);
        let usym = SymbolicSparseColMatRef::new_checked(n, n, &u_col_ptr, None, &u_row_idx);
        let symbolic = factorize_symbolic_cholesky(
            usym,
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams::default(),
        )
        .map_err(symbolic_error)?;
        let side = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(_) => Side::Lower,
            SymbolicCholeskyRaw::Simplicial(_) => Side::Upper,
        };
        let (p_col_ptr, p_row_idx, slot) =
            permuted_pattern(&col_ptr, &row_idx, &inv, side == Side::Upper);
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(Self {
            n,
            permuted_values: vec![0.0; p_row_idx.len()],
            permuted_rhs: vec![0.0; n],
            col_ptr: p_col_ptr,
            row_idx: p_row_idx,
            slot,
            side,
            fwd,
            symbolic,
            l_values,
            mem: MemBuffer::new(req),
            kind: None,
            pcg: std::array::from_fn(|_| vec![0.0; n]),
            refactor_next: false,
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

    /// Whether faer chose its supernodal (rather than simplicial) factorisation for this pattern.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Number of stored entries of the factor.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric factorisation of the matrix with these values (in the order of the `row_idx`
    /// given to [`SymmetricSolver::new`]).
    pub fn factorize(&mut self, values: &[f64]) -> Result<FactorKind, LinearSolveError> {
        assert_eq!(
            values.len(),
            self.slot.len(),
            "values do not match the pattern"
        );
        self.gather(values);
        self.refactor_next = false;
        self.factorize_permuted()
    }

    /// Writes the caller's values into the permuted pattern.
    fn gather(&mut self, values: &[f64]) {
        for (&v, &j) in values.iter().zip(&self.slot) {
            self.permuted_values[j] = v;
        }
    }

    /// Numeric factorisation of the gathered values.
    fn factorize_permuted(&mut self) -> Result<FactorKind, LinearSolveError> {
        let values = &self.permuted_values;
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
            self.side,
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
            self.side,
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

    /// Solves A x = b in place for the matrix with these values by conjugate gradients
    /// preconditioned with the last factorisation (of an older matrix), when that is a Cholesky
    /// one. Returns the iteration count, or `None` — with `rhs` untouched — when there is no such
    /// factorisation, when the last call needed more than half the limit or
    /// [`SymmetricSolver::invalidate_reuse`] was called since, or when conjugate gradients do not
    /// converge within the limit or meet a direction of non-positive curvature (the new matrix
    /// is not positive definite): the caller then factorises ([`SymmetricSolver::factorize`],
    /// which also re-arms the reuse) and solves directly.
    pub fn solve_reused(&mut self, values: &[f64], rhs: &mut [f64], reuse: Reuse) -> Option<usize> {
        assert_eq!(
            values.len(),
            self.slot.len(),
            "values do not match the pattern"
        );
        assert_eq!(
            rhs.len(),
            self.n,
            "right-hand side does not match the matrix"
        );
        if self.kind != Some(FactorKind::Llt) || self.refactor_next {
            return None;
        }
        self.gather(values);
        let iterations = self.pcg(rhs, reuse)?;
        self.refactor_next = 2 * iterations > reuse.max_iterations;
        Some(iterations)
    }

    /// Makes the next [`SymmetricSolver::solve_reused`] decline (the caller factorises).
    pub fn invalidate_reuse(&mut self) {
        self.refactor_next = true;
    }

    /// A copy of the factorisation that [`SymmetricSolver::solve_reused`] would precondition
    /// with, when there is one (a Cholesky factor not declined for the next solve): the factor's
    /// values, which with the symbolic structure of this pattern are the whole factorisation.
    pub fn reusable_factor(&self) -> Option<Vec<f64>> {
        (self.kind == Some(FactorKind::Llt) && !self.refactor_next).then(|| self.l_values.clone())
    }

    /// How many values this pattern's factor holds.
    pub fn factor_len(&self) -> usize {
        self.l_values.len()
    }

    /// Makes `l_values` (from [`SymmetricSolver::reusable_factor`] of a solver with this
    /// pattern) the factorisation the next reused solve preconditions with. Refused, with
    /// nothing changed, when the length does not match this pattern's factor.
    pub fn restore_factor(&mut self, l_values: &[f64]) -> Result<(), LinearSolveError> {
        if l_values.len() != self.l_values.len() {
            return Err(LinearSolveError::Symbolic(format!(
                "a saved factor of {} values for a pattern whose factor has {}",
                l_values.len(),
                self.l_values.len()
            )));
        }
        self.l_values.copy_from_slice(l_values);
        self.kind = Some(FactorKind::Llt);
        self.refactor_next = false;
        Ok(())
    }

    /// y = A x in the permuted order, A symmetric from the stored triangle.
    fn permuted_product(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let v = &self.permuted_values;
        for c in 0..self.n {
            let xc = x[c];
            let mut yc = 0.0;
            let range = self.col_ptr[c]..self.col_ptr[c + 1];
            for (&r, &a) in self.row_idx[range.clone()].iter().zip(&v[range]) {
                if r == c {
                    yc += a * xc;
                } else {
                    y[r] += a * xc;
                    yc += a * x[r];
                }
            }
            y[c] += yc;
        }
    }

    /// Solves with the stored factorisation (of this `kind`) in the permuted order, in place.
    fn solve_permuted(&mut self, kind: FactorKind, z: &mut [f64]) {
        let mat = MatMut::from_column_major_slice_mut(z, self.n, 1);
        let stack = MemStack::new(&mut self.mem);
        match kind {
            FactorKind::Llt => LltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack),
            FactorKind::Ldlt => LdltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack),
        }
    }

    /// Preconditioned conjugate gradients on the gathered matrix; on convergence writes the
    /// solution into `rhs` and returns the iteration count.
    fn pcg(&mut self, rhs: &mut [f64], reuse: Reuse) -> Option<usize> {
        let [mut x, mut r, mut z, mut p, mut ap] = std::mem::take(&mut self.pcg);
        // x₀ = 0, r₀ = b: the first iterate is the energy-optimal multiple of the old
        // factorisation's solution M⁻¹ b, and every iteration counted costs one product and one
        // preconditioning.
        for (ri, &old) in r.iter_mut().zip(&self.fwd) {
            *ri = rhs[old];
        }
        x.iter_mut().for_each(|v| *v = 0.0);
        z.copy_from_slice(&r);
        self.solve_permuted(FactorKind::Llt, &mut z);
        let mut rz: f64 = r.iter().zip(&z).map(|(u, v)| u * v).sum();
        let norm_b = rz.sqrt();
        let mut result = None;
        if rz == 0.0 {
            result = Some(0);
        } else if norm_b.is_finite() {
            p.copy_from_slice(&z);
            for it in 1..=reuse.max_iterations {
                self.permuted_product(&p, &mut ap);
                let pap: f64 = p.iter().zip(&ap).map(|(u, v)| u * v).sum();
                // Not positive (or NaN): the matrix is not positive definite.
                if pap.is_nan() || pap <= 0.0 {
                    break;
                }
                let alpha = rz / pap;
                for i in 0..self.n {
                    x[i] += alpha * p[i];
                    r[i] -= alpha * ap[i];
                }
                z.copy_from_slice(&r);
                self.solve_permuted(FactorKind::Llt, &mut z);
                let rz_new: f64 = r.iter().zip(&z).map(|(u, v)| u * v).sum();
                if !rz_new.is_finite() {
                    break;
                }
                // |rz| so that a round-off-level negative value at convergence still converges.
                if rz_new.abs().sqrt() <= reuse.tolerance * norm_b {
                    result = Some(it);
                    break;
                }
                if rz_new < 0.0 {
                    break;
                }
                let beta = rz_new / rz;
                rz = rz_new;
                for i in 0..self.n {
                    p[i] = z[i] + beta * p[i];
                }
            }
        }
        if result.is_some() {
            if x.iter().all(|v| v.is_finite()) {
                for (&xi, &old) in x.iter().zip(&self.fwd) {
                    rhs[old] = xi;
                }
            } else {
                result = None;
            }
        }
        self.pcg = [x, r, z, p, ap];
        result
    }

    /// Solves A x = b in place with the last factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolveError> {
        let kind = self
            .kind
            .ok_or(LinearSolveError::Singular { pivot: None })?;
        let mut z = std::mem::take(&mut self.permuted_rhs);
        for (p, &old) in z.iter_mut().zip(&self.fwd) {
            *p = rhs[old];
        }
        self.solve_permuted(kind, &mut z);
        for (&p, &old) in z.iter().zip(&self.fwd) {
            rhs[old] = p;
        }
        self.permuted_rhs = z;
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearSolveError::Singular { pivot: None })
        }
    }
}

/// The pattern (`col_ptr`, `row_idx`, lower triangle, no duplicate entries) permuted by `inv`
/// (unknown → position),
/// stored as its upper or lower triangle (CSC, sorted rows), and where each entry went.
fn permuted_pattern(
    col_ptr: &[usize],
    row_idx: &[usize],
    inv: &[usize],
    upper: bool,
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let n = inv.len();
    let mut entries: Vec<(usize, usize, usize)> = Vec::with_capacity(row_idx.len());
    for c in 0..n {
        for (k, &r) in row_idx
            .iter()
            .enumerate()
            .take(col_ptr[c + 1])
            .skip(col_ptr[c])
        {
            let (a, b) = (inv[r].min(inv[c]), inv[r].max(inv[c]));
            // (column, row): the upper triangle has row ≤ column.
            entries.push(if upper { (b, a, k) } else { (a, b, k) });
        }
    }
    entries.sort_unstable();
    let mut p_col_ptr = vec![0usize; n + 1];
    let mut p_row_idx = Vec::with_capacity(entries.len());
    let mut slot = vec![0usize; entries.len()];
    for (j, &(c, r, k)) in entries.iter().enumerate() {
        p_col_ptr[c + 1] += 1;
        p_row_idx.push(r);
        slot[k] = j;
    }
    for c in 0..n {
        p_col_ptr[c + 1] += p_col_ptr[c];
    }
    (p_col_ptr, p_row_idx, slot)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 7-point Laplacian (plus the identity) of an m×m×m grid: lower triangle, CSC.
    fn grid(m: usize) -> (usize, Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = m * m * m;
        let id = |i: usize, j: usize, k: usize| (i * m + j) * m + k;
        let (mut cp, mut ri, mut v) = (vec![0], Vec::new(), Vec::new());
        for i in 0..m {
            for j in 0..m {
                for k in 0..m {
                    let c = id(i, j, k);
                    let mut col = vec![(c, 7.0)];
                    if k + 1 < m {
                        col.push((id(i, j, k + 1), -1.0));
                    }
                    if j + 1 < m {
                        col.push((id(i, j + 1, k), -1.0));
                    }
                    if i + 1 < m {
                        col.push((id(i + 1, j, k), -1.0));
                    }
                    col.sort_by_key(|e| e.0);
                    for (r, x) in col {
                        ri.push(r);
                        v.push(x);
                    }
                    cp.push(ri.len());
                }
            }
        }
        (n, cp, ri, v)
    }

    /// Solves A y = A x with the factorised `s` (A symmetric from its lower triangle `cp`, `ri`,
    /// `v`) and returns max |y − x|.
    fn solve_error(
        s: &mut SymmetricSolver,
        cp: &[usize],
        ri: &[usize],
        v: &[f64],
        x: &[f64],
    ) -> f64 {
        let mut b = product(cp, ri, v, x);
        s.solve_in_place(&mut b).unwrap();
        max_diff(&b, x)
    }

    #[test]
    fn the_permuted_solve_is_the_amd_factor_and_solves_the_system() {
        // faer factorises the two small grids simplicially and the larger one supernodally:
        // both routes of the permuted pattern (upper resp. lower triangle) are checked.
        let mut variants = Vec::new();
        for m in [3, 9, 14] {
            let (n, cp, ri, v) = grid(m);
            let amd = factorize_symbolic_cholesky(
                SymbolicSparseColMatRef::new_checked(n, n, &cp, None, &ri),
                Side::Lower,
                SymmetricOrdering::Amd,
                CholeskySymbolicParams::default(),
            )
            .unwrap();
            let mut s = SymmetricSolver::new(n, cp.clone(), ri.clone()).unwrap();
            variants.push(s.is_supernodal());
            assert_eq!(s.factor_nnz(), amd.len_val(), "m = {m}");
            assert_eq!(s.factorize(&v).unwrap(), FactorKind::Llt);
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let err = solve_error(&mut s, &cp, &ri, &v, &x);
            assert!(err < 1e-12, "m = {m}: {err}");
        }
        assert_eq!(
            variants,
            [false, false, true],
            "faer's choice of variant changed"
        );
    }

    #[test]
    fn an_indefinite_matrix_falls_back_to_ldlt_and_is_solved() {
        // The grid Laplacian with 7 and −2 alternating on the diagonal: symmetric, indefinite,
        // regular.
        let (n, cp, ri, mut v) = grid(4);
        for c in 0..n {
            for k in cp[c]..cp[c + 1] {
                if ri[k] == c {
                    v[k] = if c % 2 == 0 { 7.0 } else { -2.0 };
                }
            }
        }
        let mut s = SymmetricSolver::new(n, cp.clone(), ri.clone()).unwrap();
        assert_eq!(s.factorize(&v).unwrap(), FactorKind::Ldlt);
        let x: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 0.21).cos()).collect();
        let err = solve_error(&mut s, &cp, &ri, &v, &x);
        assert!(err < 1e-9, "{err}");
    }

    /// b = A x for A symmetric from its lower triangle.
    fn product(cp: &[usize], ri: &[usize], v: &[f64], x: &[f64]) -> Vec<f64> {
        let mut b = vec![0.0; x.len()];
        for c in 0..x.len() {
            for k in cp[c]..cp[c + 1] {
                let r = ri[k];
                b[r] += v[k] * x[c];
                if r != c {
                    b[c] += v[k] * x[r];
                }
            }
        }
        b
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_reused_factorisation_solves_a_changed_matrix_to_the_tolerance() {
        // grid(6) is factorised simplicially (upper triangle stored), grid(14) supernodally
        // (lower): the product and the preconditioner run on both.
        for m in [6, 14] {
            reused_solve_on_grid(m);
        }
    }

    fn reused_solve_on_grid(m: usize) {
        let (n, cp, ri, v) = grid(m);
        let mut s = SymmetricSolver::new(n, cp.clone(), ri.clone()).unwrap();
        assert_eq!(s.is_supernodal(), m > 9);
        let reuse = Reuse {
            max_iterations: 50,
            tolerance: 1e-12,
        };
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.13).cos()).collect();
        // Nothing to reuse before the first factorisation; the right-hand side is left alone.
        let mut b = product(&cp, &ri, &v, &x);
        let b0 = b.clone();
        assert_eq!(s.solve_reused(&v, &mut b, reuse), None);
        assert_eq!(b, b0);
        s.factorize(&v).unwrap();
        // A changed matrix (diagonal scaled by up to 26 %): conjugate gradients on the old factor.
        let v2: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(k, &a)| {
                if a > 0.0 {
                    a * (1.0 + 0.3 * ((k % 7) as f64 / 7.0))
                } else {
                    a
                }
            })
            .collect();
        let mut b = product(&cp, &ri, &v2, &x);
        let iterations = s.solve_reused(&v2, &mut b, reuse).expect("reused");
        assert!((2..=25).contains(&iterations), "{iterations}");
        let err = max_diff(&b, &x);
        assert!(err < 1e-9, "reused solve error {err}");
        // Invalidated, it declines until the next factorisation.
        s.invalidate_reuse();
        let mut b = product(&cp, &ri, &v2, &x);
        assert_eq!(s.solve_reused(&v2, &mut b, reuse), None);
        s.factorize(&v2).unwrap();
        assert_eq!(
            s.solve_reused(&v2, &mut b, reuse),
            Some(1),
            "same matrix: the first iterate is exact"
        );
        assert!(max_diff(&b, &x) < 1e-12);
    }

    #[test]
    fn reuse_declines_when_conjugate_gradients_cannot_converge_or_needed_many_iterations() {
        let (n, cp, ri, v) = grid(4);
        let mut s = SymmetricSolver::new(n, cp.clone(), ri.clone()).unwrap();
        s.factorize(&v).unwrap();
        let x: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 0.21).cos()).collect();
        // An indefinite matrix: negative curvature or no convergence within two iterations.
        let mut v2 = v.clone();
        for c in 0..n {
            for k in cp[c]..cp[c + 1] {
                if ri[k] == c && c % 2 == 1 {
                    v2[k] = -2.0;
                }
            }
        }
        let tight = Reuse {
            max_iterations: 2,
            tolerance: 1e-14,
        };
        let mut b = product(&cp, &ri, &v2, &x);
        let b0 = b.clone();
        assert_eq!(s.solve_reused(&v2, &mut b, tight), None);
        assert_eq!(b, b0, "a declined solve leaves the right-hand side");
        // A solve that needs more than half the limit succeeds, but the next one declines.
        let v3: Vec<f64> = v
            .iter()
            .map(|&a| if a > 0.0 { 1.5 * a } else { a })
            .collect();
        let loose = Reuse {
            max_iterations: 16,
            tolerance: 1e-10,
        };
        let mut b = product(&cp, &ri, &v3, &x);
        let it = s.solve_reused(&v3, &mut b, loose).expect("converges");
        assert!(it > 8 && it <= 16, "{it}");
        assert!(max_diff(&b, &x) < 1e-8);
        let mut b = product(&cp, &ri, &v3, &x);
        assert_eq!(s.solve_reused(&v3, &mut b, loose), None);
    }
}
