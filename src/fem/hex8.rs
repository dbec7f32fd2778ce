//! The 8-node hexahedron: trilinear shape functions, 2×2×2 Gauss quadrature, and the total
//! Lagrangian Q1/P0 (mean dilatation) element kernel.
//!
//! Element energy
//!   Π_e = Σ_g w_g det J0_g W̄(C_g) + V U(Θ),   Θ = v/V,   v = Σ_g w_g det J0_g det F_g,
//! with W̄ the isochoric (plus muscle) energy at each Gauss point and U the volumetric energy at the
//! element's mean dilatation Θ: the one pressure per element p = U'(Θ) is condensed out. Forces and
//! tangent are the exact first and second derivatives of Π_e with respect to the current nodal
//! positions, so the tangent is symmetric:
//!   f = Σ_g w det J0 Bᵀ S + p ∂v/∂x,
//!   K = Σ_g w det J0 (Bᵀ ℂ B + G S Gᵀ ⊗ I) + U''(Θ)/V ∂v/∂x ⊗ ∂v/∂x + p ∂²v/∂x²,
//! where ∂(det F)/∂x_a = J g_a and ∂²(det F)/∂x_ai∂x_bj = J (g_ai g_bj − g_aj g_bi), g_a = F⁻ᵀ ∇_X N_a.

// Index loops over nodes, Gauss points and components read like the formulas they implement;
// `!(d > 0.0)` deliberately treats NaN as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use crate::material::{FibreState, TissueMaterial};
use crate::mesh::HEX_NODE_COORDS;
use crate::{Mat3, Vec3};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// Gauss points of the 2×2×2 rule: (ξ, η, ζ) = ±1/√3, all weights 1.
pub fn gauss_points() -> [[f64; 3]; 8] {
    let g = 1.0 / 3.0f64.sqrt();
    let mut p = [[0.0; 3]; 8];
    for (k, n) in HEX_NODE_COORDS.iter().enumerate() {
        p[k] = [n[0] * g, n[1] * g, n[2] * g];
    }
    p
}

/// Trilinear shape functions N_a(ξ) = ⅛ (1 + ξ ξ_a)(1 + η η_a)(1 + ζ ζ_a) in VTK node order.
pub fn shape_functions(xi: &[f64; 3]) -> [f64; 8] {
    let mut n = [0.0; 8];
    for (a, c) in HEX_NODE_COORDS.iter().enumerate() {
        n[a] = 0.125 * (1.0 + xi[0] * c[0]) * (1.0 + xi[1] * c[1]) * (1.0 + xi[2] * c[2]);
    }
    n
}

/// ∂N_a/∂ξ in the reference cube.
pub fn shape_gradients(xi: &[f64; 3]) -> [[f64; 3]; 8] {
    let mut d = [[0.0; 3]; 8];
    for (a, c) in HEX_NODE_COORDS.iter().enumerate() {
        let (u, v, w) = (1.0 + xi[0] * c[0], 1.0 + xi[1] * c[1], 1.0 + xi[2] * c[2]);
        d[a] = [
            0.125 * c[0] * v * w,
            0.125 * u * c[1] * w,
            0.125 * u * v * c[2],
        ];
    }
    d
}

/// Why an element could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ElementError {
    /// det F ≤ 0 (or not finite) at a Gauss point: the element is inverted.
    Inverted {
        /// Gauss point index (0–7).
        gauss: usize,
        /// The offending det F.
        det_f: f64,
    },
    /// The reference Jacobian is not positive at a Gauss point (bad mesh).
    BadReference {
        /// Gauss point index (0–7).
        gauss: usize,
        /// det(∂X/∂ξ).
        det_j0: f64,
    },
}

/// Reference-configuration data of one element: ∇_X N_a and w det J0 at each Gauss point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementGeometry {
    /// ∇_X N_a at Gauss point g: `grad[g][a]` (1/m).
    pub grad: [[Vec3; 8]; 8],
    /// Quadrature weight times det J0 at each Gauss point (m³).
    pub wdet: [f64; 8],
    /// Reference volume V = Σ w det J0 (m³).
    pub volume: f64,
}

impl ElementGeometry {
    /// Computes the geometry; fails when det J0 ≤ 0 at a Gauss point (inverted or degenerate).
    pub fn new(x0: &[Vec3; 8]) -> Result<Self, ElementError> {
        let gp = gauss_points();
        let mut grad = [[Vec3::zeros(); 8]; 8];
        let mut wdet = [0.0; 8];
        for g in 0..8 {
            let dn = shape_gradients(&gp[g]);
            // J0 = ∂X/∂ξ: column k = Σ_a X_a ∂N_a/∂ξ_k.
            let mut j0 = Mat3::zeros();
            for a in 0..8 {
                for k in 0..3 {
                    for i in 0..3 {
                        j0[(i, k)] += x0[a][i] * dn[a][k];
                    }
                }
            }
            let det = j0.determinant();
            if !(det > 0.0) {
                return Err(ElementError::BadReference {
                    gauss: g,
                    det_j0: det,
                });
            }
            let jinv_t = j0.try_inverse().ok_or(ElementError::BadReference {
                gauss: g,
                det_j0: det,
            })?;
            let jinv_t = jinv_t.transpose();
            for a in 0..8 {
                grad[g][a] = jinv_t * Vec3::new(dn[a][0], dn[a][1], dn[a][2]);
            }
            wdet[g] = det;
        }
        Ok(Self {
            grad,
            wdet,
            volume: wdet.iter().sum(),
        })
    }
}

/// Output of one element evaluation, in buffers the caller owns (no allocation).
#[derive(Debug, Clone)]
pub struct ElementOutput {
    /// Internal force ∂Π_e/∂x (N), 24 entries: node a, component i at 3a + i.
    pub force: [f64; 24],
    /// Tangent ∂²Π_e/∂x² (N/m), 24×24 row-major, symmetric. Untouched when not requested.
    pub tangent: [f64; 576],
    /// Element energy Π_e (J).
    pub energy: f64,
    /// Smallest det F over the Gauss points.
    pub min_det_f: f64,
    /// Mean dilatation Θ = v/V.
    pub theta: f64,
    /// Scratch of the tangent: B_g and w ℂ_g B_g stacked over the Gauss points (see
    /// [`evaluate`]); kept here so that an evaluation neither allocates nor clears them.
    stacked_b: [f64; 48 * 24],
    stacked_cb: [f64; 48 * 24],
    /// Spatial gradients g (row g: g_a of Gauss point g, 8×24), p w J g, and Gᵀ (p w J G).
    stacked_g: [f64; 8 * 24],
    stacked_pg: [f64; 8 * 24],
    pressure: [f64; 576],
}

impl Default for ElementOutput {
    fn default() -> Self {
        Self {
            force: [0.0; 24],
            tangent: [0.0; 576],
            energy: 0.0,
            min_det_f: 1.0,
            theta: 1.0,
            stacked_b: [0.0; 48 * 24],
            stacked_cb: [0.0; 48 * 24],
            stacked_g: [0.0; 8 * 24],
            stacked_pg: [0.0; 8 * 24],
            pressure: [0.0; 576],
        }
    }
}

/// Evaluates the Q1/P0 hex8 at current nodal positions `x` (m).
///
/// `fibre`, when given, adds the muscle term with its reference direction and activation.
/// `pressure_offset` λ (Pa) is the element's augmented-Lagrangian multiplier of the volume
/// constraint: it adds λ (Θ − 1) to the volumetric energy density, so the element pressure is
/// p = λ + U'(Θ) (0 for the plain penalty form; see `SolverSettings::volume_augmentations`).
/// Fails with [`ElementError::Inverted`] when det F ≤ 0 at any Gauss point (the caller names the
/// element).
///
/// On x86-64 CPUs with AVX2 the same code runs compiled for AVX2 (chosen at run time, so the
/// binary stays baseline x86-64): wider registers only, no fused multiply-add and no
/// reassociation, so the results are bit-identical to the baseline build's.
pub fn evaluate(
    geom: &ElementGeometry,
    x: &[Vec3; 8],
    tissue: &TissueMaterial,
    fibre: Option<&FibreState<'_>>,
    pressure_offset: f64,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of a
            // `target_feature(enable = "avx2")` function.
            return unsafe {
                evaluate_avx2(geom, x, tissue, fibre, pressure_offset, want_tangent, out)
            };
        }
    }
    evaluate_baseline(geom, x, tissue, fibre, pressure_offset, want_tangent, out)
}

/// [`evaluate`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn evaluate_avx2(
    geom: &ElementGeometry,
    x: &[Vec3; 8],
    tissue: &TissueMaterial,
    fibre: Option<&FibreState<'_>>,
    pressure_offset: f64,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    evaluate_baseline(geom, x, tissue, fibre, pressure_offset, want_tangent, out)
}

/// [`evaluate`] without the run-time dispatch: the kernel compiled for baseline x86-64 (a test
/// checks that the AVX2 path changes no bit). Inlined into both entry points of [`evaluate`].
#[inline(always)]
pub fn evaluate_baseline(
    geom: &ElementGeometry,
    x: &[Vec3; 8],
    tissue: &TissueMaterial,
    fibre: Option<&FibreState<'_>>,
    pressure_offset: f64,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    // Pass 1: deformation gradients and the mean dilatation.
    let mut fs = [Mat3::zeros(); 8];
    let mut dets = [0.0; 8];
    let mut v = 0.0;
    let mut min_det = f64::INFINITY;
    for g in 0..8 {
        let mut f = Mat3::zeros();
        for a in 0..8 {
            f += x[a] * geom.grad[g][a].transpose();
        }
        let det = f.determinant();
        if !(det > 0.0) || !det.is_finite() {
            return Err(ElementError::Inverted {
                gauss: g,
                det_f: det,
            });
        }
        min_det = min_det.min(det);
        fs[g] = f;
        dets[g] = det;
        v += geom.wdet[g] * det;
    }
    let vol0 = geom.volume;
    let theta = v / vol0;
    let (u, p, dp) = tissue.volumetric(theta);
    let (u, p) = if pressure_offset != 0.0 {
        (u + pressure_offset * (theta - 1.0), p + pressure_offset)
    } else {
        (u, p)
    };

    out.force = [0.0; 24];
    let mut dv = [0.0; 24];
    let mut energy = vol0 * u;
    // Stacked over the Gauss points (column-major, row 6g + k): the strain-displacement rows
    // B_g (6×24) and w ℂ_g B_g, so that the material part of the tangent is one product
    // Σ_g B_gᵀ w ℂ_g B_g = Bᵀ (wℂB) (a 24×48 by 48×24 matrix product, SIMD in faer).
    let (bs, cbs) = (&mut out.stacked_b, &mut out.stacked_cb);
    // Per Gauss point: w (∇_X N_a · S ∇_X N_b) and p w J g_a (the geometric and pressure terms).
    let mut geo = [0.0; 64];

    for g in 0..8 {
        let f = &fs[g];
        let w = geom.wdet[g];
        let c = f.transpose() * f;
        let r = tissue.response(&c, fibre, false, want_tangent);
        energy += w * r.energy;
        let gr = &geom.grad[g];
        // B_a (6×3): δE (engineering shears) = B_a δx_a, at bs[(6g + k) + 48 (3a + i)].
        let mut b = [[0.0; 6]; 24];
        for a in 0..8 {
            let ga = &gr[a];
            for i in 0..3 {
                let col = &mut b[3 * a + i];
                col[0] = f[(i, 0)] * ga[0];
                col[1] = f[(i, 1)] * ga[1];
                col[2] = f[(i, 2)] * ga[2];
                col[3] = f[(i, 0)] * ga[1] + f[(i, 1)] * ga[0];
                col[4] = f[(i, 1)] * ga[2] + f[(i, 2)] * ga[1];
                col[5] = f[(i, 0)] * ga[2] + f[(i, 2)] * ga[0];
            }
        }
        let s = &r.stress;
        let sv = [
            s[(0, 0)],
            s[(1, 1)],
            s[(2, 2)],
            s[(0, 1)],
            s[(1, 2)],
            s[(0, 2)],
        ];
        // Spatial gradients g_a = F⁻ᵀ ∇_X N_a for the volumetric terms.
        let finv_t = f.try_inverse().unwrap_or_else(Mat3::zeros).transpose();
        let wj = w * dets[g];
        let mut gs = [Vec3::zeros(); 8];
        for a in 0..8 {
            gs[a] = finv_t * gr[a];
            for i in 0..3 {
                let col = &b[3 * a + i];
                let mut fi = 0.0;
                for k in 0..6 {
                    fi += col[k] * sv[k];
                }
                out.force[3 * a + i] += w * fi;
                dv[3 * a + i] += wj * gs[a][i];
            }
        }
        if want_tangent {
            let t = &r.tangent;
            for (p, col) in b.iter().enumerate() {
                let base = 48 * p + 6 * g;
                bs[base..base + 6].copy_from_slice(col);
                for k in 0..6 {
                    let mut acc = 0.0;
                    for l in 0..6 {
                        acc += t[k][l] * col[l];
                    }
                    cbs[base + k] = w * acc;
                }
            }
            let sg: [Vec3; 8] = std::array::from_fn(|bn| s * gr[bn]);
            for a in 0..8 {
                for bn in a..8 {
                    geo[a * 8 + bn] += w * gr[a].dot(&sg[bn]);
                }
            }
            let pwj = p * wj;
            for a in 0..8 {
                for i in 0..3 {
                    out.stacked_g[g + 8 * (3 * a + i)] = gs[a][i];
                    out.stacked_pg[g + 8 * (3 * a + i)] = pwj * gs[a][i];
                }
            }
        }
    }
    for (k, d) in dv.iter().enumerate() {
        out.force[k] += p * d;
    }
    if want_tangent {
        // The product is symmetric, so its column-major result is the row-major tangent.
        transpose_times(&mut out.tangent, &out.stacked_b, &out.stacked_cb);
        // P = Σ_g p w J g ⊗ g; the p ∂²v term of block (a, b) is P_(ai)(bj) − P_(aj)(bi).
        transpose_times(&mut out.pressure, &out.stacked_g, &out.stacked_pg);
        let pm = &out.pressure;
        let c = dp / vol0;
        for a in 0..8 {
            for bn in a..8 {
                let gab = geo[a * 8 + bn];
                for i in 0..3 {
                    let row = (3 * a + i) * 24 + 3 * bn;
                    for j in 0..3 {
                        // Geometric term, p ∂²v: J (g_ai g_bj − g_aj g_bi), and U''/V ∂v ⊗ ∂v.
                        let mut m = if i == j {
                            gab
                        } else {
                            pm[(3 * a + i) * 24 + 3 * bn + j] - pm[(3 * a + j) * 24 + 3 * bn + i]
                        };
                        m += c * dv[3 * a + i] * dv[3 * bn + j];
                        out.tangent[row + j] += m;
                    }
                }
            }
        }
        // Mirror the upper block triangle (node pairs b ≥ a) into the lower one.
        for r in 0..24 {
            for col in 0..(3 * (r / 3)) {
                out.tangent[r * 24 + col] = out.tangent[col * 24 + r];
            }
        }
    }
    out.energy = energy;
    out.min_det_f = min_det;
    out.theta = theta;
    Ok(())
}

/// dst (24×24, column-major) = aᵀ b for column-major a, b with 24 columns and equal row counts.
fn transpose_times(dst: &mut [f64; 576], a: &[f64], b: &[f64]) {
    let rows = a.len() / 24;
    matmul(
        MatMut::from_column_major_slice_mut(dst, 24, 24),
        Accum::Replace,
        MatRef::from_column_major_slice(a, rows, 24).transpose(),
        MatRef::from_column_major_slice(b, rows, 24),
        1.0,
        Par::Seq,
    );
}

/// Consistent mass of one element as 8×8 scalars m_ab = ρ ∫ N_a N_b dV (kg), row-major; the
/// 24×24 mass is m_ab I₃. Uses the 2×2×2 rule (exact for the trilinear product on parallelepipeds).
pub fn consistent_mass(geom: &ElementGeometry, density: f64) -> [f64; 64] {
    let gp = gauss_points();
    let mut m = [0.0; 64];
    for g in 0..8 {
        let n = shape_functions(&gp[g]);
        for a in 0..8 {
            for b in 0..8 {
                m[a * 8 + b] += density * geom.wdet[g] * n[a] * n[b];
            }
        }
    }
    m
}
