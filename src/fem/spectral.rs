//! The positive semi-definite part of a symmetric 24×24 element matrix, for the Rayleigh β term
//! (`MaterialParams::damping_positive_part`).
//!
//! An element's tangent is indefinite wherever a stress softens it: the orbicularis oris's
//! active fibre stress (its isochoric part compresses the tissue across the fibre by a third of
//! the fibre stress, and the initial-stress stiffness of that compression is negative) and the
//! pressure of squeezed tissue. Stiffness-proportional damping β K with such a
//! K is a negative damping in those modes. The spectral projection K⁺ = Σ max(λᵢ, 0) vᵢ vᵢᵀ is
//! the nearest positive semi-definite matrix (in the Frobenius norm), so β K⁺ never adds energy
//! and leaves every stiffening mode as it was.

use nalgebra::{Cholesky, SMatrix, SymmetricEigen};

type M24 = SMatrix<f64, 24, 24>;

/// Relative shift of the definiteness test: an element matrix whose smallest eigenvalue is
/// above −`DEFINITE_SHIFT` · (largest diagonal entry) counts as positive semi-definite (round-off
/// and the six zero rigid-body modes).
pub const DEFINITE_SHIFT: f64 = 1e-10;

/// K⁺ of the symmetric row-major matrix `k` when `k` has an eigenvalue below the tolerance of
/// [`DEFINITE_SHIFT`]; `None` when `k` is positive semi-definite, which a Cholesky
/// factorisation of the shifted matrix decides at a fraction of the eigendecomposition's cost.
pub fn positive_part(k: &[f64; 576]) -> Option<[f64; 576]> {
    let m = M24::from_row_slice(k);
    let scale = (0..24).map(|i| m[(i, i)].abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        return None;
    }
    let shifted = m + M24::identity() * (DEFINITE_SHIFT * scale);
    if Cholesky::new(shifted).is_some() {
        return None;
    }
    // K⁺ = K − Σ_{λ<0} λ v vᵀ: the negative eigenvalues are few (about seven in the face).
    let eig = SymmetricEigen::new(m);
    let mut out = *k;
    for (j, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda >= 0.0 {
            continue;
        }
        let v = eig.eigenvectors.column(j);
        for r in 0..24 {
            let lv = lambda * v[r];
            for c in 0..24 {
                out[r * 24 + c] -= lv * v[c];
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric matrix with the given eigenvalues in a fixed, non-trivial basis.
    fn with_spectrum(lambda: &[f64; 24]) -> [f64; 576] {
        let seed = M24::from_fn(|r, c| ((r * 31 + c * 17) as f64 * 0.37).sin());
        let q = seed.qr().q();
        let m = q
            * M24::from_diagonal(&nalgebra::SVector::<f64, 24>::from_row_slice(lambda))
            * q.transpose();
        let mut out = [0.0; 576];
        for r in 0..24 {
            for c in 0..24 {
                out[r * 24 + c] = 0.5 * (m[(r, c)] + m[(c, r)]);
            }
        }
        out
    }

    #[test]
    fn a_positive_semi_definite_matrix_is_left_alone() {
        let mut lambda = [0.0; 24];
        for (i, l) in lambda.iter_mut().enumerate().skip(6) {
            *l = 10.0 + i as f64;
        }
        assert!(positive_part(&with_spectrum(&lambda)).is_none());
        assert!(positive_part(&[0.0; 576]).is_none());
    }

    #[test]
    fn a_small_negative_eigenvalue_is_projected() {
        // Far below round-off but far above the test's shift: the definiteness test must see it.
        let mut lambda = [0.0; 24];
        for (i, l) in lambda.iter_mut().enumerate().skip(6) {
            *l = 1.0 + i as f64;
        }
        lambda[0] = -1e-7 * 23.0;
        assert!(positive_part(&with_spectrum(&lambda)).is_some());
    }

    #[test]
    fn negative_eigenvalues_are_removed_and_the_rest_kept() {
        let mut lambda = [0.0; 24];
        for (i, l) in lambda.iter_mut().enumerate() {
            *l = i as f64 - 3.5; // four negative, twenty positive
        }
        let k = with_spectrum(&lambda);
        let kp = positive_part(&k).expect("indefinite");
        let mut clamped = lambda;
        clamped.iter_mut().for_each(|l| *l = l.max(0.0));
        let expected = with_spectrum(&clamped);
        let err = kp
            .iter()
            .zip(expected.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{err}");
        // K − K⁺ is the negative part: negative semi-definite, so K⁺ ⪰ K.
        let neg = M24::from_row_slice(&k) - M24::from_row_slice(&kp);
        let e = SymmetricEigen::new(neg).eigenvalues;
        assert!(e.max() < 1e-12, "{}", e.max());
    }
}
