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
            // 40·c10: volume change stays well under 1 % in the experiments without locking the
            // Q1/P0 element (see the README's choice of κ).
            bulk_modulus: 1.0e5,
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
}

impl Default for MaterialParams {
    fn default() -> Self {
        Self {
            tissue: TissueMaterial::default(),
            muscle: MuscleMaterial::default(),
            density: 1040.0,
            rayleigh_alpha: 19.0,
            rayleigh_beta: 0.055,
        }
    }
}
