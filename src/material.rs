//! Constitutive laws: their parameters (here) and their energy, stress and tangent
//! (implementations are added by the finite-element engine).
//!
//! Units: stresses and moduli in Pa, density in kg/m³.

/// Volumetric energy U(J) of the nearly incompressible tissue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VolumetricLaw {
    /// U(J) = κ/2 (J − 1)².
    Quadratic,
    /// U(J) = κ/2 (ln J)².
    Logarithmic,
}

/// Five-parameter Mooney–Rivlin tissue on the isochoric invariants Ī1, Ī2 plus a volumetric term:
/// W = c10(Ī1−3) + c01(Ī2−3) + c11(Ī1−3)(Ī2−3) + c20(Ī1−3)² + c02(Ī2−3)² + U(J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TissueMaterial {
    /// c10 in Pa (reference: 2500).
    pub c10: f64,
    /// c01 in Pa (reference: 0).
    pub c01: f64,
    /// c11 in Pa (reference: 0).
    pub c11: f64,
    /// c20 in Pa (reference: 1175).
    pub c20: f64,
    /// c02 in Pa (reference: 0).
    pub c02: f64,
    /// Bulk modulus κ in Pa.
    pub bulk_modulus: f64,
    /// Form of the volumetric energy.
    pub volumetric: VolumetricLaw,
}

impl Default for TissueMaterial {
    fn default() -> Self {
        Self {
            c10: 2500.0,
            c01: 0.0,
            c11: 0.0,
            c20: 1175.0,
            c02: 0.0,
            // 400·c10. At 1e5 the benchmark cube loses 1.6 % of its volume; 1e6 brings it to
            // 0.16 % and the Q1/P0 element does not lock (1e6 → 1e7 changes the cube's reaction by
            // 0.4 %). The reference toolkit's 10·c10 relied on a hard volume constraint.
            bulk_modulus: 1.0e6,
            volumetric: VolumetricLaw::Quadratic,
        }
    }
}

/// The transversely isotropic muscle term (Weiss 1996, Blemker 2005) added in muscle elements.
///
/// With fibre direction a0 and isochoric fibre stretch λ̄ = J^(−1/3)|F a0|, the fibre stress is
/// f(λ̄) = a·σmax·fl(λ̄) + f_p(λ̄), entering the Cauchy stress as (λ̄ f / J)(a⊗a − I/3).
/// Passive part: 0 for λ̄ ≤ 1; s·C3(exp(C4(λ̄−1)) − 1) for 1 < λ̄ < λ*; continued linearly (C¹)
/// beyond λ*; s = σmax when `scale_passive_by_sigma_max`, else s = 1 Pa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleMaterial {
    /// Maximum active fibre stress σmax in Pa (reference: 100 kPa).
    pub sigma_max: f64,
    /// Passive exponential scale C3 (dimensionless, reference 0.05).
    pub c3: f64,
    /// Passive exponential rate C4 (dimensionless, reference 6.6).
    pub c4: f64,
    /// Stretch λ* beyond which the passive curve is continued linearly (reference 1.4).
    pub lambda_star: f64,
    /// Scale the passive term by σmax (Blemker) or leave C3 in Pa (the generic toolkit muscle).
    pub scale_passive_by_sigma_max: bool,
    /// Apply Blemker's piecewise-quadratic active force–length factor fl(λ̄) (off by default).
    pub force_length: bool,
}

impl Default for MuscleMaterial {
    fn default() -> Self {
        Self {
            sigma_max: 1.0e5,
            c3: 0.05,
            c4: 6.6,
            lambda_star: 1.4,
            scale_passive_by_sigma_max: true,
            force_length: false,
        }
    }
}

/// Everything material in one place: tissue, muscle, density and Rayleigh damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialParams {
    /// Passive tissue law.
    pub tissue: TissueMaterial,
    /// Muscle term of the orbicularis oris elements.
    pub muscle: MuscleMaterial,
    /// Density in kg/m³ (reference 1040).
    pub density: f64,
    /// Rayleigh mass-proportional damping α in 1/s (reference 19).
    pub rayleigh_alpha: f64,
    /// Rayleigh stiffness-proportional damping β in s (reference 0.055).
    pub rayleigh_beta: f64,
    /// Whether the β K damping takes each element tangent's positive semi-definite part K⁺
    /// (true) instead of the full tangent K (false, the default: MODEL.md's "K the tangent
    /// stiffness", as the reference's code assembles it).
    ///
    /// The tangent is indefinite where a stress softens the tissue. The OO's active term acts on
    /// the isochoric fibre stretch, so its stress compresses the tissue across the fibre by a
    /// third of the fibre stress, and the initial-stress stiffness of that compression is
    /// negative; squeezed tissue's pressure does the same. There β K is a negative damping. A
    /// slow ramp never excites those modes; a step of the activation from rest does, and no
    /// halving of the step gets below the instability. β K⁺ (`crate::fem::spectral`) never adds
    /// energy, and no mode is damped less than with K (see the README, "Step inputs").
    pub damping_positive_part: bool,
}

impl Default for MaterialParams {
    fn default() -> Self {
        Self {
            tissue: TissueMaterial::default(),
            muscle: MuscleMaterial::default(),
            density: 1040.0,
            rayleigh_alpha: 19.0,
            rayleigh_beta: 0.055,
            damping_positive_part: false,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Constitutive implementations.
//
// Every law is written as a scalar energy Ψ(I1, I2, I3, I4) of the invariants of the right
// Cauchy–Green tensor C = FᵀF (I4 = a0·C a0 for the fibre direction a0). The second
// Piola–Kirchhoff stress and the material tangent follow by the chain rule
//   S = 2 Σ_a Ψ_a ∂I_a/∂C,
//   ℂ = 4 [Σ_ab Ψ_ab ∂I_a/∂C ⊗ ∂I_b/∂C + Σ_a Ψ_a ∂²I_a/∂C∂C],
// with ∂I1/∂C = I, ∂I2/∂C = I1 I − C, ∂I3/∂C = I3 C⁻¹, ∂I4/∂C = a0⊗a0, ∂²I2/∂C² = I⊗I − 𝕀,
// ∂²I3/∂C² = I3 (C⁻¹⊗C⁻¹ − C⁻¹⊙C⁻¹). Writing all laws through one such kernel keeps the
// derivatives in one place, where the finite-difference tests pin them.
// ---------------------------------------------------------------------------------------------

use crate::{Mat3, Vec3};

/// Voigt index pairs in the order used by [`Tangent6`]: 11, 22, 33, 12, 23, 13.
pub const VOIGT: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)];

/// A material tangent ℂ = 4 ∂²Ψ/∂C∂C (Pa) in Voigt form: entry `[I][J]` is ℂ_ijkl with
/// (i, j) = `VOIGT[I]`, (k, l) = `VOIGT[J]`. Multiplying by a Green–Lagrange strain vector with
/// *engineering* shears (2E12, 2E23, 2E13) gives the stress increment δS in tensor components.
pub type Tangent6 = [[f64; 6]; 6];

/// An invalid material constant: names the parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialError {
    /// Parameter name, e.g. `tissue.c10`.
    pub parameter: String,
    /// The offending value.
    pub value: f64,
    /// What is required.
    pub requirement: &'static str,
}

impl std::fmt::Display for MaterialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "material parameter {} = {} is invalid: {}",
            self.parameter, self.value, self.requirement
        )
    }
}
impl std::error::Error for MaterialError {}

fn check(name: &str, value: f64, ok: bool, requirement: &'static str) -> Result<(), MaterialError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(MaterialError {
            parameter: name.to_string(),
            value,
            requirement,
        })
    }
}

/// The muscle term at one material point: law, unit fibre direction a0 in the reference
/// configuration, activation a ∈ [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FibreState<'a> {
    /// The muscle law.
    pub law: &'a MuscleMaterial,
    /// Unit reference fibre direction.
    pub a0: Vec3,
    /// Activation (dimensionless).
    pub activation: f64,
}

/// Energy density (J/m³), second Piola–Kirchhoff stress S (Pa) and optionally the tangent ℂ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointResponse {
    /// Strain-energy density Ψ (J/m³ of reference volume).
    pub energy: f64,
    /// Second Piola–Kirchhoff stress S (Pa).
    pub stress: Mat3,
    /// Material tangent ℂ = 2 ∂S/∂C (Pa), zero when not requested.
    pub tangent: Tangent6,
}

impl VolumetricLaw {
    /// U(J)/κ, U'(J)/κ and U''(J)/κ for J > 0.
    ///
    /// Quadratic: U = κ/2 (J−1)², U' = κ(J−1), U'' = κ.
    /// Logarithmic: U = κ/2 (ln J)², U' = κ ln J / J, U'' = κ (1 − ln J)/J².
    #[inline]
    pub fn unit_derivatives(self, j: f64) -> (f64, f64, f64) {
        match self {
            VolumetricLaw::Quadratic => (0.5 * (j - 1.0) * (j - 1.0), j - 1.0, 1.0),
            VolumetricLaw::Logarithmic => {
                let l = j.ln();
                (0.5 * l * l, l / j, (1.0 - l) / (j * j))
            }
        }
    }
}

impl TissueMaterial {
    /// Checks every constant: c10 > 0, c01, c20, c02 ≥ 0, c11 finite, κ > 0.
    pub fn validate(&self) -> Result<(), MaterialError> {
        check("tissue.c10", self.c10, self.c10 > 0.0, "must be > 0")?;
        check("tissue.c01", self.c01, self.c01 >= 0.0, "must be >= 0")?;
        check("tissue.c11", self.c11, true, "must be finite")?;
        check("tissue.c20", self.c20, self.c20 >= 0.0, "must be >= 0")?;
        check("tissue.c02", self.c02, self.c02 >= 0.0, "must be >= 0")?;
        check(
            "tissue.bulk_modulus",
            self.bulk_modulus,
            self.bulk_modulus > 0.0,
            "must be > 0",
        )
    }

    /// Volumetric energy U(J) (J/m³), pressure p = U'(J) (Pa) and U''(J) (Pa) for J > 0.
    #[inline]
    pub fn volumetric(&self, j: f64) -> (f64, f64, f64) {
        let (u, du, ddu) = self.volumetric.unit_derivatives(j);
        let k = self.bulk_modulus;
        (k * u, k * du, k * ddu)
    }

    /// Small-strain shear modulus μ = 2(c10 + c01) (Pa).
    pub fn shear_modulus(&self) -> f64 {
        2.0 * (self.c10 + self.c01)
    }

    /// The isochoric Mooney–Rivlin response (plus the muscle term when `fibre` is given and,
    /// when `pointwise_volumetric`, U(J) evaluated at the point's own J — the element instead
    /// applies U at the mean dilatation Θ, so it calls this with `false`).
    ///
    /// W = c10(Ī1−3) + c01(Ī2−3) + c11(Ī1−3)(Ī2−3) + c20(Ī1−3)² + c02(Ī2−3)²,
    /// Ī1 = J^(−2/3) I1, Ī2 = J^(−4/3) I2, J = √I3. `c` must be symmetric positive definite.
    // Inlined so that the AVX2 entry of `hex8::evaluate` compiles it with AVX2 too.
    #[inline(always)]
    pub fn response(
        &self,
        c: &Mat3,
        fibre: Option<&FibreState<'_>>,
        pointwise_volumetric: bool,
        want_tangent: bool,
    ) -> PointResponse {
        let i1 = c.trace();
        let c2 = c * c;
        let i2 = 0.5 * (i1 * i1 - c2.trace());
        let i3 = c.determinant();
        let j = i3.sqrt();
        // Powers of I3 used by the chain rule.
        let t13 = inv_cbrt(i3);
        let t23 = t13 * t13;
        let b1 = i1 * t13; // Ī1
        let b2 = i2 * t23; // Ī2
        let (d1, d2) = (b1 - 3.0, b2 - 3.0);

        // Derivatives of W in (Ī1, Ī2).
        let w1 = self.c10 + self.c11 * d2 + 2.0 * self.c20 * d1;
        let w2 = self.c01 + self.c11 * d1 + 2.0 * self.c02 * d2;
        let (w11, w22, w12) = (2.0 * self.c20, 2.0 * self.c02, self.c11);
        let mut energy = self.c10 * d1
            + self.c01 * d2
            + self.c11 * d1 * d2
            + self.c20 * d1 * d1
            + self.c02 * d2 * d2;

        // ∂Ī1/∂(I1, I3), ∂Ī2/∂(I2, I3) and their second derivatives.
        let inv_i3 = 1.0 / i3;
        let b1_1 = t13;
        let b1_3 = -b1 * inv_i3 / 3.0;
        let b1_13 = -t13 * inv_i3 / 3.0;
        let b1_33 = 4.0 / 9.0 * b1 * inv_i3 * inv_i3;
        let b2_2 = t23;
        let b2_3 = -2.0 / 3.0 * b2 * inv_i3;
        let b2_23 = -2.0 / 3.0 * t23 * inv_i3;
        let b2_33 = 10.0 / 9.0 * b2 * inv_i3 * inv_i3;

        // Ψ_a and Ψ_ab over (I1, I2, I3, I4).
        let mut p = [0.0; 4];
        let mut pp = [[0.0; 4]; 4];
        p[0] = w1 * b1_1;
        p[1] = w2 * b2_2;
        p[2] = w1 * b1_3 + w2 * b2_3;
        // Σ W_kl ∂v_k ∂v_l with v = (Ī1, Ī2): gradient rows g1 = (b1_1, 0, b1_3), g2 = (0, b2_2, b2_3).
        let g1 = [b1_1, 0.0, b1_3];
        let g2 = [0.0, b2_2, b2_3];
        for a in 0..3 {
            for b in 0..3 {
                pp[a][b] = w11 * g1[a] * g1[b]
                    + w22 * g2[a] * g2[b]
                    + w12 * (g1[a] * g2[b] + g2[a] * g1[b]);
            }
        }
        pp[0][2] += w1 * b1_13;
        pp[2][0] += w1 * b1_13;
        pp[1][2] += w2 * b2_23;
        pp[2][1] += w2 * b2_23;
        pp[2][2] += w1 * b1_33 + w2 * b2_33;

        if pointwise_volumetric {
            // Ψ = U(√I3): Ψ_3 = U'/(2J), Ψ_33 = U''/(4J²) − U'/(4J³).
            let (u, du, ddu) = self.volumetric(j);
            energy += u;
            p[2] += du / (2.0 * j);
            pp[2][2] += ddu / (4.0 * j * j) - du / (4.0 * j * j * j);
        }

        let mut a0 = Vec3::zeros();
        if let Some(fs) = fibre {
            a0 = fs.a0;
            let i4 = (c * a0).dot(&a0);
            let s4 = i4.sqrt();
            let t16 = t13.sqrt(); // I3^(−1/6)
            let lam = s4 * t16; // λ̄
            let (wf, f, df) = fs.law.fibre_energy(lam, fs.activation);
            energy += wf;
            // ∂λ̄/∂(I3, I4) and second derivatives.
            let l4 = 0.5 * t16 / s4;
            let l3 = -lam * inv_i3 / 6.0;
            let l44 = -0.25 * t16 / (s4 * i4);
            let l34 = -t16 * inv_i3 / (12.0 * s4);
            let l33 = 7.0 / 36.0 * lam * inv_i3 * inv_i3;
            p[2] += f * l3;
            p[3] += f * l4;
            pp[2][2] += df * l3 * l3 + f * l33;
            pp[3][3] += df * l4 * l4 + f * l44;
            let m = df * l3 * l4 + f * l34;
            pp[2][3] += m;
            pp[3][2] += m;
        }

        let cinv = c.try_inverse().unwrap_or_else(Mat3::zeros);
        let id = Mat3::identity();
        let a0a0 = a0 * a0.transpose();
        let di = [id, id * i1 - c, cinv * i3, a0a0];
        let mut stress = Mat3::zeros();
        for (k, d) in di.iter().enumerate() {
            stress += d * (2.0 * p[k]);
        }

        let mut tangent = [[0.0; 6]; 6];
        if want_tangent {
            // ℂ = 4 [Σ_xy Ψ_xy D_x ⊗ D_y + Ψ_2 (I ⊗ I − 𝕀) + Ψ_3 I3 (C⁻¹ ⊗ C⁻¹ − C⁻¹ ⊙ C⁻¹)] with
            // D_x = ∂I_x/∂C in Voigt order; the first sum as Σ_x D_x ⊗ (Σ_y Ψ_xy D_y), the
            // invariants the element has (I4 only with a fibre), the upper triangle mirrored.
            let n_inv = if fibre.is_some() { 4 } else { 3 };
            let mut dv = [[0.0; 6]; 4];
            for k in 0..n_inv {
                for (v, &(i, jj)) in VOIGT.iter().enumerate() {
                    dv[k][v] = di[k][(i, jj)];
                }
            }
            let mut wv = [[0.0; 6]; 4];
            for x in 0..n_inv {
                for b in 0..6 {
                    let mut acc = 0.0;
                    for y in 0..n_inv {
                        acc += pp[x][y] * dv[y][b];
                    }
                    wv[x][b] = acc;
                }
            }
            let ci: [f64; 6] = std::array::from_fn(|v| cinv[VOIGT[v]]);
            let p2i3 = p[2] * i3;
            for (a, &(i, jj)) in VOIGT.iter().enumerate() {
                for (b, &(k, l)) in VOIGT.iter().enumerate().skip(a) {
                    let mut s = 0.0;
                    for x in 0..n_inv {
                        s += dv[x][a] * wv[x][b];
                    }
                    // I ⊗ I − 𝕀 (symmetric identity 𝕀_ijkl = ½(δ_ik δ_jl + δ_il δ_jk)).
                    let ii = if a < 3 && b < 3 { 1.0 } else { 0.0 };
                    let sym_id = if a == b {
                        if a < 3 { 1.0 } else { 0.5 }
                    } else {
                        0.0
                    };
                    s += p[1] * (ii - sym_id);
                    let odot = 0.5 * (cinv[(i, k)] * cinv[(jj, l)] + cinv[(i, l)] * cinv[(jj, k)]);
                    s += p2i3 * (ci[a] * ci[b] - odot);
                    tangent[a][b] = 4.0 * s;
                    tangent[b][a] = 4.0 * s;
                }
            }
        }
        PointResponse {
            energy,
            stress,
            tangent,
        }
    }
}

/// x^(−1/3) to within 1 ulp for positive normal x: an initial guess from the exponent bits
/// (within 3.7 %) and four Newton steps y ← y + y (1 − x y³)/3, each squaring the relative error
/// (written as a small correction, so exact cubes such as 1 and 8 come out exact).
/// `powf` (glibc) and `cbrt` (a correctly rounded software routine here) were together 11–15 % of
/// a coarse-level run; this is a few nanoseconds. Other x fall back to `powf`.
#[inline]
pub fn inv_cbrt(x: f64) -> f64 {
    if !x.is_normal() || x < 0.0 {
        return x.powf(-1.0 / 3.0);
    }
    // ≈ 4/3 of the bits of 1.0, tuned for the smallest largest error of the guess.
    const MAGIC: u64 = 0x553f_0000_0000_0000;
    let mut y = f64::from_bits(MAGIC - x.to_bits() / 3);
    for _ in 0..4 {
        y += y * (1.0 - x * y * y * y) / 3.0;
    }
    y
}

/// Blemker's optimal fibre stretch, taken as the rest length (the OO is near optimal at rest).
const FL_OPTIMAL_STRETCH: f64 = 1.0;

impl MuscleMaterial {
    /// Checks σmax ≥ 0, C3 ≥ 0, C4 > 0, λ* > 1.
    pub fn validate(&self) -> Result<(), MaterialError> {
        check(
            "muscle.sigma_max",
            self.sigma_max,
            self.sigma_max >= 0.0,
            "must be >= 0",
        )?;
        check("muscle.c3", self.c3, self.c3 >= 0.0, "must be >= 0")?;
        check("muscle.c4", self.c4, self.c4 > 0.0, "must be > 0")?;
        check(
            "muscle.lambda_star",
            self.lambda_star,
            self.lambda_star > 1.0,
            "must be > 1",
        )
    }

    /// Blemker's active force–length factor fl(λ) and its integral G(λ) = ∫₁^λ fl, with the
    /// optimal stretch at rest: fl = 9(λ−0.4)² on [0.4, 0.6], 1 − 4(1−λ)² on (0.6, 1.4),
    /// 9(λ−1.6)² on [1.4, 1.6], 0 outside [0.4, 1.6] (continuous, not C¹ at 0.6 and 1.4).
    pub fn force_length(lambda: f64) -> (f64, f64, f64) {
        let l = lambda / FL_OPTIMAL_STRETCH;
        let mid = |x: f64| (x - 1.0) + 4.0 / 3.0 * (1.0 - x).powi(3);
        let (fl, dfl, g) = if l < 0.4 {
            (0.0, 0.0, mid(0.6) - 3.0 * 0.2f64.powi(3))
        } else if l <= 0.6 {
            (
                9.0 * (l - 0.4).powi(2),
                18.0 * (l - 0.4),
                mid(0.6) - 3.0 * (0.2f64.powi(3) - (l - 0.4).powi(3)),
            )
        } else if l < 1.4 {
            (1.0 - 4.0 * (1.0 - l).powi(2), 8.0 * (1.0 - l), mid(l))
        } else if l <= 1.6 {
            (
                9.0 * (l - 1.6).powi(2),
                18.0 * (l - 1.6),
                mid(1.4) + 3.0 * ((l - 1.6).powi(3) + 0.2f64.powi(3)),
            )
        } else {
            (0.0, 0.0, mid(1.4) + 3.0 * 0.2f64.powi(3))
        };
        (fl, dfl / FL_OPTIMAL_STRETCH, g * FL_OPTIMAL_STRETCH)
    }

    /// The passive fibre stress f_p(λ̄) (Pa), its derivative and its integral ∫₁^λ̄ f_p.
    ///
    /// f_p = 0 for λ̄ ≤ 1; s·C3(exp(C4(λ̄−1)) − 1) for 1 < λ̄ < λ*; beyond λ* the tangent line
    /// at λ* (C¹). s = σmax when `scale_passive_by_sigma_max`, else 1 Pa.
    pub fn passive(&self, lambda: f64) -> (f64, f64, f64) {
        if lambda <= 1.0 {
            return (0.0, 0.0, 0.0);
        }
        let s = if self.scale_passive_by_sigma_max {
            self.sigma_max
        } else {
            1.0
        } * self.c3;
        let c4 = self.c4;
        let exp_part = |l: f64| {
            let e = (c4 * (l - 1.0)).exp();
            (s * (e - 1.0), s * c4 * e, s * ((e - 1.0) / c4 - (l - 1.0)))
        };
        if lambda < self.lambda_star {
            exp_part(lambda)
        } else {
            let (f0, df0, w0) = exp_part(self.lambda_star);
            let d = lambda - self.lambda_star;
            (f0 + df0 * d, df0, w0 + f0 * d + 0.5 * df0 * d * d)
        }
    }

    /// Fibre energy W_f(λ̄) (J/m³, with W_f' = f), fibre stress f = a·σmax·fl + f_p (Pa) and f'.
    /// The active part is a·σmax·(λ̄ − 1) (or a·σmax·G(λ̄) with the force–length factor): a
    /// potential at fixed activation, so the element tangent stays symmetric.
    pub fn fibre_energy(&self, lambda: f64, activation: f64) -> (f64, f64, f64) {
        let (fp, dfp, wp) = self.passive(lambda);
        let am = activation * self.sigma_max;
        let (fa, dfa, wa) = if self.force_length {
            let (fl, dfl, g) = Self::force_length(lambda);
            (am * fl, am * dfl, am * g)
        } else {
            (am, 0.0, am * (lambda - 1.0))
        };
        (wp + wa, fp + fa, dfp + dfa)
    }
}

impl MaterialParams {
    /// Checks every constant (tissue, muscle, density > 0, α, β ≥ 0).
    pub fn validate(&self) -> Result<(), MaterialError> {
        self.tissue.validate()?;
        self.muscle.validate()?;
        check("density", self.density, self.density > 0.0, "must be > 0")?;
        check(
            "rayleigh_alpha",
            self.rayleigh_alpha,
            self.rayleigh_alpha >= 0.0,
            "must be >= 0",
        )?;
        check(
            "rayleigh_beta",
            self.rayleigh_beta,
            self.rayleigh_beta >= 0.0,
            "must be >= 0",
        )
    }
}

/// Cauchy stress σ = J⁻¹ F S Fᵀ (Pa).
pub fn cauchy_stress(f: &Mat3, s: &Mat3) -> Mat3 {
    f * s * f.transpose() / f.determinant()
}
