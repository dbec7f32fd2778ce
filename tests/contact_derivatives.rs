//! Contact potential vs its own derivatives: central finite differences of the energy against
//! the gradient, and of the gradient against the Hessian, at random penetrating configurations.

mod contact_common;

use contact_common::{DenseSink, Rng, evaluate};
use lipjaw::Vec3;
use lipjaw::contact::{ContactParams, ContactSurface, NodeToSurfaceContact};
use lipjaw::fem::ForceContributor;
use lipjaw::nalgebra::{DMatrix, DVector};

/// A random, well-shaped triangle (nodes 1, 2, 3, mm-sized) and a slave (node 0) at barycentric
/// coordinates ≥ 0.2 behind it at `depth` (m, > 0 penetrating) along the normal.
fn configuration(rng: &mut Rng, depth: f64) -> Vec<Vec3> {
    loop {
        let a = rng.vec(2e-3);
        let b = a + rng.vec(4e-3);
        let c = a + rng.vec(4e-3);
        let cr = (b - a).cross(&(c - a));
        let (la, lb, lc) = ((b - a).norm(), (c - b).norm(), (a - c).norm());
        // Reject slivers: area relative to the longest edge squared.
        if cr.norm() < 0.3 * la.max(lb).max(lc).powi(2) {
            continue;
        }
        let n = cr.normalize();
        let (u, v) = (rng.range(0.2, 0.6), rng.range(0.2, 0.6));
        if u + v > 0.8 {
            continue;
        }
        let p = a * (1.0 - u - v) + b * u + c * v - n * depth;
        return vec![p, a, b, c];
    }
}

fn contact(x: &[Vec3], lambda: f64) -> NodeToSurfaceContact {
    let surface = ContactSurface::from_triangles(vec![[1, 2, 3]]);
    let mut c = NodeToSurfaceContact::new(
        "fd",
        vec![0],
        &[1.6e-5],
        &surface,
        x,
        ContactParams {
            search_distance: 5e-3,
            ..ContactParams::default()
        },
    )
    .unwrap();
    c.set_state(&[lambda]);
    c
}

fn perturbed(x: &[Vec3], dof: usize, h: f64) -> Vec<Vec3> {
    let mut y = x.to_vec();
    y[dof / 3][dof % 3] += h;
    y
}

/// Max relative error of gradient vs FD energy and Hessian vs FD gradient.
fn fd_errors(x: &[Vec3], lambda: f64) -> (f64, f64, f64) {
    let mut c = contact(x, lambda);
    let (e, sink): (f64, DenseSink) = evaluate(&mut c, x);
    let h = 1e-9;
    let n = 3 * x.len();
    let mut fd_grad = DVector::zeros(n);
    let mut fd_hess = DMatrix::zeros(n, n);
    for d in 0..n {
        let (ep, sp) = evaluate(&mut c, &perturbed(x, d, h));
        let (em, sm) = evaluate(&mut c, &perturbed(x, d, -h));
        fd_grad[d] = (ep - em) / (2.0 * h);
        fd_hess.set_column(d, &((sp.grad - sm.grad) / (2.0 * h)));
    }
    let eg = (&fd_grad - &sink.grad).norm() / sink.grad.norm();
    let eh = (&fd_hess - &sink.hess).norm() / sink.hess.norm();
    (e, eg, eh)
}

#[test]
fn gradient_and_hessian_match_finite_differences_in_full_contact() {
    let mut rng = Rng::new(7);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..40 {
        let depth = rng.range(5e-5, 3e-4);
        let lambda = rng.range(0.0, 0.05);
        let x = configuration(&mut rng, depth);
        let (e, eg, eh) = fd_errors(&x, lambda);
        assert!(e > 0.0);
        worst = (worst.0.max(eg), worst.1.max(eh));
    }
    println!(
        "worst relative error: gradient {:.2e}, Hessian {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 <= 1e-6, "gradient error {}", worst.0);
    assert!(worst.1 <= 1e-6, "Hessian error {}", worst.1);
}

#[test]
fn gradient_and_hessian_match_finite_differences_in_the_onset_band() {
    // Effective penetration inside (−δ/2, δ/2): the cubic part of the regularised law.
    let mut rng = Rng::new(11);
    let delta = ContactParams::default().onset_width;
    for _ in 0..20 {
        let depth = rng.range(-0.4, 0.4) * delta;
        let x = configuration(&mut rng, depth);
        let (_, eg, eh) = fd_errors(&x, 0.0);
        assert!(
            eg <= 1e-6 && eh <= 1e-6,
            "gradient {eg:.2e}, Hessian {eh:.2e}"
        );
    }
}

#[test]
fn hessian_matches_finite_differences_at_a_concave_edge() {
    // Two triangles folded into a valley (outward normals up, towards each other); the slave is
    // below the crease, closest to the shared edge: the edge regime with its curvature term.
    let mut rng = Rng::new(5);
    for _ in 0..10 {
        let along = rng.range(0.3e-3, 0.7e-3);
        let depth = rng.range(1e-4, 3e-4);
        let x = vec![
            Vec3::new(along, 0.0, -depth),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1e-3, 0.0, 0.0),
            Vec3::new(0.5e-3, 1e-3, 1e-3),
            Vec3::new(0.5e-3, -1e-3, 1e-3),
        ];
        let surface = ContactSurface::from_triangles(vec![[1, 2, 3], [2, 1, 4]]);
        let mut c = NodeToSurfaceContact::new(
            "edge",
            vec![0],
            &[1.6e-5],
            &surface,
            &x,
            ContactParams::default(),
        )
        .unwrap();
        let (_, sink) = evaluate(&mut c, &x);
        let h = 1e-9;
        let n = 3 * x.len();
        let mut fd = DMatrix::zeros(n, n);
        for d in 0..n {
            let (_, sp) = evaluate(&mut c, &perturbed(&x, d, h));
            let (_, sm) = evaluate(&mut c, &perturbed(&x, d, -h));
            fd.set_column(d, &((sp.grad - sm.grad) / (2.0 * h)));
        }
        let err = (&fd - &sink.hess).norm() / sink.hess.norm();
        assert!(err <= 1e-6, "edge Hessian error {err:.2e}");
        // Penetration is the distance to the crease.
        let pen = c.max_penetration(&x);
        assert!((pen - depth).abs() < 1e-12, "{pen} vs {depth}");
    }
}
