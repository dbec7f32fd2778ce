//! Material laws against their own derivatives: energy → stress and stress → tangent by central
//! finite differences, zero stress at rest, objectivity.

use lipjaw::material::{
    FibreState, MuscleMaterial, TissueMaterial, VOIGT, VolumetricLaw, cauchy_stress,
};
use lipjaw::{Mat3, Vec3};

/// Tiny deterministic generator (xorshift64*) so the tests need no extra crate.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
    fn mat(&mut self, s: f64) -> Mat3 {
        Mat3::from_fn(|_, _| s * self.sym())
    }
    fn rotation(&mut self) -> Mat3 {
        let axis = Vec3::new(self.sym(), self.sym(), self.sym()).normalize();
        *nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(axis),
            3.0 * self.sym(),
        )
        .matrix()
    }
}

fn tissues() -> Vec<TissueMaterial> {
    let base = TissueMaterial::default();
    vec![
        base,
        TissueMaterial {
            c01: 800.0,
            c11: 300.0,
            c02: 450.0,
            volumetric: VolumetricLaw::Logarithmic,
            ..base
        },
    ]
}

fn muscles() -> Vec<MuscleMaterial> {
    let m = MuscleMaterial::default();
    vec![
        m,
        MuscleMaterial {
            force_length: true,
            ..m
        },
        MuscleMaterial {
            scale_passive_by_sigma_max: false,
            c3: 2000.0,
            ..m
        },
    ]
}

/// Deformations: random near-identity, strong compression, large stretch; fibre stretch below 1,
/// between 1 and λ*, and beyond λ*.
fn deformations(rng: &mut Rng, a0: &Vec3) -> Vec<Mat3> {
    let mut out = Vec::new();
    for &s in &[0.15, 0.35] {
        for _ in 0..4 {
            out.push(Mat3::identity() + rng.mat(s));
        }
    }
    for &(l, lat) in &[(0.6, 1.4), (0.8, 1.1), (1.25, 0.9), (1.6, 0.8), (2.1, 0.7)] {
        // Stretch l along a0 (approximately, plus noise), lat across, then a rotation.
        let p = a0 * a0.transpose();
        let u = p * l + (Mat3::identity() - p) * lat + rng.mat(0.03);
        out.push(rng.rotation() * u);
    }
    out
}

fn kinks(m: &MuscleMaterial) -> Vec<f64> {
    let mut k = vec![1.0, m.lambda_star];
    if m.force_length {
        k.extend([0.4, 0.6, 1.4, 1.6]);
    }
    k
}

fn fibre_stretch(f: &Mat3, a0: &Vec3) -> f64 {
    (f * a0).norm() * f.determinant().powf(-1.0 / 3.0)
}

fn check_point(t: &TissueMaterial, fibre: Option<&FibreState<'_>>, f: &Mat3, rng: &mut Rng) {
    let h = 1e-6;
    let c = f.transpose() * f;
    let r = t.response(&c, fibre, true, true);
    for _ in 0..3 {
        let df = rng.mat(1.0);
        let dc = df.transpose() * f + f.transpose() * df;
        let cp = (f + df * h).transpose() * (f + df * h);
        let cm = (f - df * h).transpose() * (f - df * h);
        let rp = t.response(&cp, fibre, true, false);
        let rm = t.response(&cm, fibre, true, false);
        // Energy → stress: dW = ½ S : dC.
        let fd = (rp.energy - rm.energy) / (2.0 * h);
        let an = 0.5 * r.stress.dot(&dc);
        let scale = an.abs().max(r.stress.norm() * dc.norm() * 1e-3);
        assert!(
            (fd - an).abs() <= 1e-6 * scale,
            "energy/stress mismatch: fd {fd} vs {an} (F = {f})"
        );
        // Stress → tangent: dS = ℂ : dE, dE = ½ dC (engineering shears in the Voigt vector).
        let fd_s = (rp.stress - rm.stress) / (2.0 * h);
        let mut de = [0.0; 6];
        for (v, &(i, j)) in VOIGT.iter().enumerate() {
            de[v] = 0.5 * dc[(i, j)] * if i == j { 1.0 } else { 2.0 };
        }
        let mut err = 0.0f64;
        let mut norm = 0.0f64;
        for (a, &(i, j)) in VOIGT.iter().enumerate() {
            let an: f64 = (0..6).map(|b| r.tangent[a][b] * de[b]).sum();
            err += (an - fd_s[(i, j)]).powi(2);
            norm += an * an;
        }
        assert!(
            err.sqrt() <= 1e-6 * norm.sqrt().max(1e-3),
            "stress/tangent mismatch {} of {} (F = {f})",
            err.sqrt(),
            norm.sqrt()
        );
        // Major symmetry of the tangent (it is a second derivative).
        for a in 0..6 {
            for b in 0..6 {
                let s = r.tangent[a][b].abs().max(1.0);
                assert!((r.tangent[a][b] - r.tangent[b][a]).abs() <= 1e-9 * s);
            }
        }
    }
}

#[test]
fn tissue_energy_stress_tangent_match_finite_differences() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let a0 = Vec3::new(1.0, 0.0, 0.0);
    for t in tissues() {
        for f in deformations(&mut rng, &a0) {
            check_point(&t, None, &f, &mut rng);
        }
    }
}

#[test]
fn muscle_energy_stress_tangent_match_finite_differences() {
    let mut rng = Rng(0xfeed_beef_0042_1337);
    let a0 = Vec3::new(0.3, -0.5, 0.8).normalize();
    let mut tested = [0usize; 3]; // below 1, between 1 and λ*, beyond λ*
    for m in muscles() {
        for &act in &[0.0, 0.05, 0.7] {
            for f in deformations(&mut rng, &a0) {
                let lam = fibre_stretch(&f, &a0);
                if kinks(&m).iter().any(|k| (lam - k).abs() < 1e-3) {
                    continue; // one-sided derivatives at a kink: central FD does not apply
                }
                tested[if lam < 1.0 {
                    0
                } else if lam < m.lambda_star {
                    1
                } else {
                    2
                }] += 1;
                let fs = FibreState {
                    law: &m,
                    a0,
                    activation: act,
                };
                for t in tissues() {
                    check_point(&t, Some(&fs), &f, &mut rng);
                }
            }
        }
    }
    assert!(
        tested.iter().all(|&n| n >= 5),
        "coverage of λ̄ ranges {tested:?}"
    );
}

#[test]
fn stress_free_at_rest() {
    let m = MuscleMaterial::default();
    for t in tissues() {
        for fibre in [
            None,
            Some(FibreState {
                law: &m,
                a0: Vec3::new(0.0, 1.0, 0.0),
                activation: 0.0,
            }),
        ] {
            let r = t.response(&Mat3::identity(), fibre.as_ref(), true, true);
            assert!(r.stress.norm() < 1e-10, "S at rest = {}", r.stress);
            assert!(r.energy.abs() < 1e-12);
        }
    }
    // Activation alone gives a deviatoric (traceless Cauchy) stress along the fibre.
    let fs = FibreState {
        law: &m,
        a0: Vec3::new(0.0, 1.0, 0.0),
        activation: 0.5,
    };
    let r = TissueMaterial::default().response(&Mat3::identity(), Some(&fs), true, false);
    assert!(r.stress.trace().abs() < 1e-9);
    assert!((r.stress[(1, 1)] - 2.0 / 3.0 * 0.5 * m.sigma_max).abs() < 1e-6);
}

#[test]
fn rotated_deformation_gives_rotated_cauchy_stress() {
    let mut rng = Rng(99);
    let m = MuscleMaterial::default();
    let a0 = Vec3::new(0.0, 0.6, 0.8);
    for t in tissues() {
        for f in deformations(&mut rng, &a0) {
            let q = rng.rotation();
            let fs = FibreState {
                law: &m,
                a0,
                activation: 0.3,
            };
            let s = |f: &Mat3| {
                let c = f.transpose() * f;
                cauchy_stress(f, &t.response(&c, Some(&fs), true, false).stress)
            };
            let s1 = s(&f);
            let s2 = s(&(q * f));
            let diff = (s2 - q * s1 * q.transpose()).norm();
            assert!(diff <= 1e-9 * s1.norm().max(1.0), "objectivity {diff}");
        }
    }
}

#[test]
fn passive_fibre_is_c1_at_lambda_star() {
    let m = MuscleMaterial::default();
    let e = 1e-7;
    let (f_lo, df_lo, _) = m.passive(m.lambda_star - e);
    let (f_hi, df_hi, _) = m.passive(m.lambda_star + e);
    assert!((f_lo - f_hi).abs() < 1e-3 * f_lo.abs() * 1e-2);
    assert!((df_lo - df_hi).abs() < 1e-5 * df_lo.abs());
    // And the unscaled variant is σmax times smaller.
    let u = MuscleMaterial {
        scale_passive_by_sigma_max: false,
        ..m
    };
    assert!((m.passive(1.2).0 / u.passive(1.2).0 - m.sigma_max).abs() < 1e-6);
}

#[test]
fn bad_constants_are_named() {
    let t = TissueMaterial {
        c10: -1.0,
        ..Default::default()
    };
    assert_eq!(t.validate().unwrap_err().parameter, "tissue.c10");
    let t = TissueMaterial {
        bulk_modulus: f64::NAN,
        ..Default::default()
    };
    assert_eq!(t.validate().unwrap_err().parameter, "tissue.bulk_modulus");
    let m = MuscleMaterial {
        lambda_star: 0.9,
        ..Default::default()
    };
    assert_eq!(m.validate().unwrap_err().parameter, "muscle.lambda_star");
}

#[test]
fn inv_cbrt_is_the_inverse_cube_root_to_round_off() {
    use lipjaw::material::inv_cbrt;
    let mut worst = 0.0f64;
    let mut x = 1e-12;
    while x < 1e12 {
        worst = worst.max((inv_cbrt(x) * x.cbrt() - 1.0).abs());
        x *= 1.0137;
    }
    assert!(worst < 2e-15, "{worst}");
    assert_eq!(inv_cbrt(1.0), 1.0);
    assert_eq!(inv_cbrt(8.0), 0.5);
    assert!(inv_cbrt(0.0).is_infinite() && inv_cbrt(-1.0).is_nan());
}
