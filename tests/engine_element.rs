//! The hex8 Q1/P0 element: shape functions, patch test, and force/tangent against finite
//! differences of energy/force on a distorted element.

#![allow(clippy::needless_range_loop)]

use lipjaw::fem::hex8::{
    ElementError, ElementGeometry, ElementOutput, evaluate, gauss_points, shape_functions,
    shape_gradients,
};
use lipjaw::material::{FibreState, MuscleMaterial, TissueMaterial, VolumetricLaw};
use lipjaw::mesh::{HEX_NODE_COORDS, HexMesh};
use lipjaw::{Mat3, Vec3};

fn distorted_reference() -> [Vec3; 8] {
    let mut x = [Vec3::zeros(); 8];
    let jitter = [
        [0.1, -0.05, 0.02],
        [-0.08, 0.04, 0.1],
        [0.05, 0.1, -0.06],
        [-0.02, -0.1, 0.03],
        [0.07, 0.02, -0.09],
        [-0.1, 0.06, 0.04],
        [0.03, -0.07, 0.08],
        [0.06, 0.03, -0.02],
    ];
    for a in 0..8 {
        let c = HEX_NODE_COORDS[a];
        // A 4 mm element, sheared and jittered.
        x[a] = Vec3::new(
            2e-3 * (c[0] + 0.2 * c[1] + jitter[a][0]),
            2e-3 * (1.1 * c[1] + jitter[a][1]),
            2e-3 * (0.9 * c[2] - 0.15 * c[0] + jitter[a][2]),
        );
    }
    x
}

#[test]
fn shape_functions_partition_unity() {
    for xi in [[0.3, -0.7, 0.1], [-1.0, 1.0, 0.5], [0.0, 0.0, 0.0]] {
        let n = shape_functions(&xi);
        assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let d = shape_gradients(&xi);
        for k in 0..3 {
            assert!(d.iter().map(|g| g[k]).sum::<f64>().abs() < 1e-15);
        }
    }
    // Kronecker property at the nodes.
    for (a, c) in HEX_NODE_COORDS.iter().enumerate() {
        let n = shape_functions(c);
        for (b, nb) in n.iter().enumerate() {
            assert!((nb - if a == b { 1.0 } else { 0.0 }).abs() < 1e-15);
        }
    }
}

#[test]
fn patch_test_homogeneous_deformation_is_reproduced() {
    let x0 = distorted_reference();
    let geom = ElementGeometry::new(&x0).unwrap();
    let f0 = Mat3::new(1.1, 0.2, -0.05, 0.03, 0.9, 0.1, -0.02, 0.05, 1.05);
    let x: [Vec3; 8] = std::array::from_fn(|a| f0 * x0[a]);
    for g in 0..8 {
        let mut f = Mat3::zeros();
        for a in 0..8 {
            f += x[a] * geom.grad[g][a].transpose();
        }
        assert!((f - f0).norm() < 1e-12, "F at Gauss point {g}: {f}");
    }
    let mut out = ElementOutput::default();
    passive_forces(&geom, &x, &mut out);
    assert!((out.theta - f0.determinant()).abs() < 1e-12);

    // Multi-element patch with a displaced interior node: under a homogeneous deformation the
    // assembled internal force at the interior node vanishes (constant stress is represented).
    let mut mesh = HexMesh::structured_box(Vec3::new(1e-2, 1e-2, 1e-2), [2, 2, 2]);
    mesh.nodes[13] += Vec3::new(1.1e-3, -0.7e-3, 0.9e-3);
    let mut f13 = Vec3::zeros();
    let mut scale = 0.0f64;
    for el in &mesh.elements {
        let xr: [Vec3; 8] = std::array::from_fn(|a| mesh.nodes[el[a]]);
        let geom = ElementGeometry::new(&xr).unwrap();
        let xc: [Vec3; 8] = std::array::from_fn(|a| f0 * xr[a]);
        passive_forces(&geom, &xc, &mut out);
        for a in 0..8 {
            let fa = Vec3::new(out.force[3 * a], out.force[3 * a + 1], out.force[3 * a + 2]);
            scale = scale.max(fa.norm());
            if el[a] == 13 {
                f13 += fa;
            }
        }
    }
    assert!(
        f13.norm() < 1e-10 * scale,
        "interior force {f13} vs {scale}"
    );
}

/// Forces (no tangent) of the default passive tissue, no muscle, no volume multiplier.
fn passive_forces(geom: &ElementGeometry, x: &[Vec3; 8], out: &mut ElementOutput) {
    let tissue = TissueMaterial::default();
    evaluate(geom, x, &tissue, None, 0.0, false, out).unwrap();
}

fn check_fd(tissue: &TissueMaterial, fibre: Option<&FibreState<'_>>, x: &[Vec3; 8]) {
    check_fd_with_offset(tissue, fibre, 0.0, x);
}

fn check_fd_with_offset(
    tissue: &TissueMaterial,
    fibre: Option<&FibreState<'_>>,
    lambda: f64,
    x: &[Vec3; 8],
) {
    let x0 = distorted_reference();
    let geom = ElementGeometry::new(&x0).unwrap();
    let mut out = ElementOutput::default();
    evaluate(&geom, x, tissue, fibre, lambda, true, &mut out).unwrap();
    let h = 1e-9; // 1e-9 m on a 4 mm element
    let mut kmax = 0.0f64;
    for v in out.tangent.iter() {
        kmax = kmax.max(v.abs());
    }
    let fmax = out.force.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut op = ElementOutput::default();
    let mut om = ElementOutput::default();
    for col in 0..24 {
        let (a, i) = (col / 3, col % 3);
        let mut xp = *x;
        let mut xm = *x;
        xp[a][i] += h;
        xm[a][i] -= h;
        evaluate(&geom, &xp, tissue, fibre, lambda, false, &mut op).unwrap();
        evaluate(&geom, &xm, tissue, fibre, lambda, false, &mut om).unwrap();
        // Energy → force.
        let fd_e = (op.energy - om.energy) / (2.0 * h);
        assert!(
            (fd_e - out.force[col]).abs() <= 1e-6 * fmax,
            "force {col}: fd {fd_e} vs {}",
            out.force[col]
        );
        // Force → tangent column.
        let mut err = 0.0f64;
        let mut nrm = 0.0f64;
        for r in 0..24 {
            let fd = (op.force[r] - om.force[r]) / (2.0 * h);
            err = err.max((fd - out.tangent[r * 24 + col]).abs());
            nrm = nrm.max(out.tangent[r * 24 + col].abs());
        }
        assert!(
            err <= 1e-6 * kmax,
            "tangent column {col}: err {err} of {kmax}"
        );
    }
    for r in 0..24 {
        for c in 0..24 {
            assert!((out.tangent[r * 24 + c] - out.tangent[c * 24 + r]).abs() <= 1e-12 * kmax);
        }
    }
}

fn deformed(scale: f64) -> [Vec3; 8] {
    let x0 = distorted_reference();
    let f0 = Mat3::new(0.8, 0.25, -0.1, 0.05, 1.3, 0.12, -0.07, 0.1, 0.95);
    let wobble = [
        [0.3, -0.2, 0.1],
        [-0.1, 0.25, -0.2],
        [0.2, 0.1, 0.3],
        [-0.3, -0.1, 0.05],
        [0.1, 0.3, -0.25],
        [-0.2, 0.05, 0.2],
        [0.15, -0.3, -0.1],
        [0.05, 0.2, 0.15],
    ];
    std::array::from_fn(|a| {
        f0 * x0[a] + Vec3::new(wobble[a][0], wobble[a][1], wobble[a][2]) * (scale * 1e-3)
    })
}

/// The run-time AVX2 dispatch of `evaluate` (where the CPU has AVX2) gives the baseline kernel's
/// numbers bit for bit: no fused multiply-add, no reassociation.
#[test]
fn the_dispatched_kernel_equals_the_baseline_kernel_bit_for_bit() {
    let m = MuscleMaterial::default();
    let fs = FibreState {
        law: &m,
        a0: Vec3::new(0.6, 0.0, 0.8),
        activation: 0.4,
    };
    let geom = ElementGeometry::new(&distorted_reference()).unwrap();
    let x = deformed(0.6);
    let tissue = TissueMaterial::default();
    for fibre in [None, Some(&fs)] {
        let (mut a, mut b) = (ElementOutput::default(), ElementOutput::default());
        evaluate(&geom, &x, &tissue, fibre, 0.0, true, &mut a).unwrap();
        lipjaw::fem::hex8::evaluate_baseline(&geom, &x, &tissue, fibre, 0.0, true, &mut b).unwrap();
        let bits = |o: &ElementOutput| {
            let mut v: Vec<u64> = o
                .force
                .iter()
                .chain(&o.tangent)
                .map(|f| f.to_bits())
                .collect();
            v.extend([o.energy.to_bits(), o.min_det_f.to_bits(), o.theta.to_bits()]);
            v
        };
        assert!(bits(&a) == bits(&b), "fibre {}", fibre.is_some());
    }
}

#[test]
fn tangent_and_force_match_finite_differences_on_distorted_element() {
    let m = MuscleMaterial::default();
    let a0 = Vec3::new(0.6, 0.0, 0.8);
    for tissue in [
        TissueMaterial::default(),
        TissueMaterial {
            c01: 500.0,
            c11: 200.0,
            bulk_modulus: 1e6,
            volumetric: VolumetricLaw::Logarithmic,
            ..Default::default()
        },
    ] {
        for s in [0.2, 0.6] {
            let x = deformed(s);
            check_fd(&tissue, None, &x);
            for act in [0.0, 0.4] {
                let fs = FibreState {
                    law: &m,
                    a0,
                    activation: act,
                };
                check_fd(&tissue, Some(&fs), &x);
            }
        }
    }
}

/// The augmented-Lagrangian multiplier λ of the volume constraint adds λ (Θ − 1) V to the element
/// energy: force and tangent stay its exact derivatives (λ ∂v/∂x and λ ∂²v/∂x²), and a
/// multiplier changes the force by exactly λ ∂v/∂x = λ (force at λ + 1 Pa − force at λ).
#[test]
fn the_volume_multiplier_enters_energy_force_and_tangent_consistently() {
    for lambda in [-3.0e3, 2.5e4] {
        for s in [0.2, 0.6] {
            check_fd_with_offset(&TissueMaterial::default(), None, lambda, &deformed(s));
        }
    }
    let geom = ElementGeometry::new(&distorted_reference()).unwrap();
    let x = deformed(0.6);
    let tissue = TissueMaterial::default();
    let (mut a, mut b) = (ElementOutput::default(), ElementOutput::default());
    evaluate(&geom, &x, &tissue, None, 0.0, false, &mut a).unwrap();
    evaluate(&geom, &x, &tissue, None, 1.0e4, false, &mut b).unwrap();
    assert_eq!(a.theta, b.theta);
    let de = b.energy - a.energy;
    assert!(
        (de - 1.0e4 * (a.theta - 1.0) * geom.volume).abs() <= 1e-12 * a.energy.abs().max(1e-18),
        "energy change {de}"
    );
}

#[test]
fn inverted_element_is_reported_with_its_gauss_point() {
    let x0 = distorted_reference();
    let geom = ElementGeometry::new(&x0).unwrap();
    let mut x = x0;
    x[6] = x0[0] - (x0[6] - x0[0]) * 0.5; // fold one corner through the element
    let mut out = ElementOutput::default();
    let e = evaluate(
        &geom,
        &x,
        &TissueMaterial::default(),
        None,
        0.0,
        true,
        &mut out,
    )
    .unwrap_err();
    assert!(matches!(e, ElementError::Inverted { .. }));
    // A mirrored (left-handed) reference element is rejected as a bad reference.
    let mut bad = x0;
    bad.swap(0, 1);
    bad.swap(2, 3);
    bad.swap(4, 5);
    bad.swap(6, 7);
    assert!(matches!(
        ElementGeometry::new(&bad),
        Err(ElementError::BadReference { .. })
    ));
    let _ = gauss_points();
}

/// Smallest and largest eigenvalue of a 24×24 element tangent, and the smallest's eigenvector.
fn tangent_spectrum(tangent: &[f64; 576]) -> (f64, f64, nalgebra::DVector<f64>) {
    let k = nalgebra::DMatrix::from_row_slice(24, 24, tangent);
    let eig = nalgebra::SymmetricEigen::new(k);
    let j = eig.eigenvalues.imin();
    (
        eig.eigenvalues[j],
        eig.eigenvalues.max(),
        eig.eigenvectors.column(j).into_owned(),
    )
}

#[test]
fn active_fibre_stress_makes_the_element_tangent_indefinite() {
    // Why `MaterialParams::damping_positive_part` exists. The active term a·σmax·(λ̄ − 1) acts on
    // the isochoric stretch, so besides the tension along the fibre its stress compresses the
    // tissue across it by a third of the fibre stress, and the initial-stress stiffness of that
    // compression is negative. On a 4 mm cube at rest with the fibre along x, at activation 1
    // the tangent's smallest eigenvalue is −σmax·h/3 (h = 2 mm, the half-width), a rotation
    // about the fibre axis, and it outweighs the tissue's shear stiffness (c10 = 2.5 kPa): βK
    // with that tangent is a negative damping. At activation 0 the tangent is positive
    // semi-definite (six zero rigid-body modes).
    let h = 2e-3;
    let x0: [Vec3; 8] = std::array::from_fn(|a| {
        let c = HEX_NODE_COORDS[a];
        Vec3::new(h * c[0], h * c[1], h * c[2])
    });
    let geom = ElementGeometry::new(&x0).unwrap();
    let tissue = TissueMaterial::default();
    let law = MuscleMaterial::default();
    let spectrum = |activation: f64| {
        let fibre = FibreState {
            law: &law,
            a0: Vec3::x(),
            activation,
        };
        let mut out = ElementOutput::default();
        evaluate(&geom, &x0, &tissue, Some(&fibre), 0.0, true, &mut out).unwrap();
        tangent_spectrum(&out.tangent)
    };
    let (passive_min, passive_max, _) = spectrum(0.0);
    assert!(
        passive_min >= -1e-9 * passive_max,
        "passive tangent not positive semi-definite: {passive_min} (max {passive_max})"
    );
    let (active_min, active_max, mode) = spectrum(1.0);
    eprintln!(
        "element tangent at rest: activation 0 [{passive_min:.3e}, {passive_max:.3e}], activation 1 [{active_min:.3e}, {active_max:.3e}] N/m"
    );
    let expected = -law.sigma_max * h / 3.0;
    assert!(
        (active_min - expected).abs() <= 1e-3 * expected.abs(),
        "smallest eigenvalue {active_min} N/m, expected −σmax·h/3 = {expected}"
    );
    // The mode is the linearised rotation about the fibre axis: u = (0, z, −y) at the nodes.
    let rotation =
        nalgebra::DVector::from_iterator(24, x0.iter().flat_map(|p| [0.0, p.z, -p.y])).normalize();
    let overlap = mode.dot(&rotation).abs();
    assert!(overlap > 0.999, "mode overlaps the rotation by {overlap}");
}
