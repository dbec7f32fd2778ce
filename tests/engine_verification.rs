//! Verification: linear-limit convergence of a cantilever, incompressibility without locking on
//! the benchmark cube, and the benchmark's sanity (reaction balance, symmetry).

use lipjaw::Vec3;
use lipjaw::fem::bench_cube::{self, CubeCase};
use lipjaw::fem::{ElementMaterial, Model, ModelSpec, NodeConstraint};
use lipjaw::material::TissueMaterial;
use lipjaw::mesh::HexMesh;

/// Tip deflection of a cantilever (length 50 mm, 5 mm square section) under a small tip shear
/// load P, meshed (8k, k, k).
fn cantilever_tip(k: usize, p_total: f64) -> f64 {
    let (l, b) = (0.05, 0.005);
    let mesh = HexMesh::structured_box(Vec3::new(l, b, b), [8 * k, k, k]);
    let mut spec = ModelSpec::new(
        mesh,
        ElementMaterial {
            tissue: TissueMaterial::default(),
            muscle: None,
        },
    );
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x < 1e-12 {
            spec.constraints[i] = NodeConstraint::Fixed;
        }
    }
    spec.settings.tolerance = 1e-10;
    let mut m = Model::new(spec).unwrap();
    // Consistent nodal loads of a uniform traction on the tip face (bilinear weights).
    let tip: Vec<usize> = (0..m.n_nodes())
        .filter(|&i| (m.rest_positions()[i].x - l).abs() < 1e-12)
        .collect();
    let weight = |c: f64| {
        if c.abs() < 1e-12 || (c - b).abs() < 1e-12 {
            0.5
        } else {
            1.0
        }
    };
    let wsum: f64 = tip
        .iter()
        .map(|&i| weight(m.rest_positions()[i].y) * weight(m.rest_positions()[i].z))
        .sum();
    let loads: Vec<(usize, Vec3)> = tip
        .iter()
        .map(|&i| {
            let w = weight(m.rest_positions()[i].y) * weight(m.rest_positions()[i].z);
            (i, Vec3::new(0.0, -p_total * w / wsum, 0.0))
        })
        .collect();
    m.solve_static(1, &mut |m: &mut Model, lam: f64| {
        for &(i, f) in &loads {
            m.set_nodal_force(i, f * lam)?;
        }
        Ok(())
    })
    .unwrap();
    let d: f64 = tip
        .iter()
        .map(|&i| m.positions()[i].y - m.rest_positions()[i].y)
        .sum::<f64>()
        / tip.len() as f64;
    -d
}

#[test]
fn cantilever_converges_to_timoshenko_in_the_linear_limit() {
    let t = TissueMaterial::default();
    let (mu, kappa) = (t.shear_modulus(), t.bulk_modulus);
    let e = 9.0 * kappa * mu / (3.0 * kappa + mu);
    let nu = (3.0 * kappa - 2.0 * mu) / (2.0 * (3.0 * kappa + mu));
    let (l, b) = (0.05f64, 0.005f64);
    let i = b.powi(4) / 12.0;
    let ks = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let p = 1e-6; // N: tip deflection ~ 1e-4 L, deep in the linear range
    let exact = p * l.powi(3) / (3.0 * e * i) + p * l / (ks * mu * b * b);
    let mut errs = Vec::new();
    let mut tips = Vec::new();
    for k in [2, 4, 8] {
        let d = cantilever_tip(k, p);
        tips.push(d);
        let err = (d - exact).abs() / exact;
        println!(
            "cantilever (8k,k,k) k={k}: tip {d:.6e} m, Timoshenko {exact:.6e} m, rel error {err:.4}"
        );
        errs.push(err);
    }
    for w in 0..errs.len() - 1 {
        let order = (errs[w] / errs[w + 1]).ln() / 2f64.ln();
        println!(
            "observed order of convergence between levels {w} and {}: {order:.2}",
            w + 1
        );
    }
    // Self-convergence (Richardson) order from the three meshes, independent of how well
    // Timoshenko theory describes the clamped 3-D beam.
    let p_self = ((tips[0] - tips[1]) / (tips[1] - tips[2])).abs().ln() / 2f64.ln();
    let extrapolated = tips[2] + (tips[2] - tips[1]) / (2f64.powf(p_self) - 1.0);
    println!(
        "self-convergence order {p_self:.2}; extrapolated tip {extrapolated:.6e} m ({:+.2} % from Timoshenko)",
        100.0 * (extrapolated - exact) / exact
    );
    assert!(
        errs[0] > errs[1] && errs[1] > errs[2],
        "not converging: {errs:?}"
    );
    assert!(errs[2] < 0.03, "finest mesh error {}", errs[2]);
    assert!(p_self > 1.0, "self-convergence order {p_self}");
    assert!((extrapolated - exact).abs() / exact < 0.02);
}

#[test]
fn benchmark_cube_is_locking_free_and_nearly_incompressible() {
    // Volume change scales like 1/κ; the bulk modulus needed for < 0.5 % under the cube loads.
    let mut table = Vec::new();
    for &kappa in &[1e5, 1e6, 1e7] {
        for &n in &[2usize, 4] {
            let r = bench_cube::run_with_bulk(CubeCase::P, n, kappa).unwrap();
            println!(
                "cube P kappa={kappa:e} n={n}: v/V = {:.6}, reaction {:.5} N, u_y(corner) {:.4} mm",
                r.volume_ratio, r.reaction_n.x, r.corner_mm.y
            );
            table.push((kappa, n, r));
        }
    }
    let get = |k: f64, n: usize| &table.iter().find(|(a, b, _)| *a == k && *b == n).unwrap().2;
    // κ = 1e6 Pa (400·c10): volume change under 0.5 %.
    for n in [2, 4] {
        assert!((1.0 - get(1e6, n).volume_ratio).abs() < 5e-3);
        assert!((1.0 - get(1e7, n).volume_ratio).abs() < 5e-4);
    }
    // No locking: a 100× stiffer bulk modulus changes the reaction by the physical amount only
    // (a locking element would stiffen without bound), and coarse ≈ fine.
    let (r6, r7) = (get(1e6, 4).reaction_n.x, get(1e7, 4).reaction_n.x);
    assert!((r7 - r6).abs() / r6 < 0.05, "κ-sensitivity {r6} vs {r7}");
    let (c, f) = (get(1e7, 2).reaction_n.x, get(1e7, 4).reaction_n.x);
    assert!((c - f).abs() / f < 0.05, "coarse {c} vs fine {f}");
}

#[test]
fn benchmark_cube_balances_and_is_symmetric() {
    for case in [CubeCase::P, CubeCase::M] {
        let r = bench_cube::run(case, 4).unwrap();
        // y–z symmetry of the corner node's transverse displacements.
        assert!((r.corner_mm.y - r.corner_mm.z).abs() < 1e-9);
        assert!(r.face_centre_mm.y.abs() < 1e-9 && r.face_centre_mm.z.abs() < 1e-9);
        match case {
            // Compression by 2 mm pushes the support in +x; the cube bulges.
            CubeCase::P => {
                assert!(r.reaction_n.x > 0.0 && r.corner_mm.y > 0.0);
                assert!((r.corner_mm.x + 2.0).abs() < 1e-9);
            }
            // Free contraction: no net reaction, shortening of order a fifth.
            CubeCase::M => {
                assert!(r.reaction_n.norm() < 1e-9);
                assert!(r.face_centre_mm.x < -1.0 && r.face_centre_mm.x > -3.5);
            }
        }
    }
}
