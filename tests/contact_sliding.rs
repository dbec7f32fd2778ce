//! The sliding lip-margin contact ([`lipjaw::contact::SlidingMarginContact`]): exact derivatives
//! of its frozen projection, re-projection when a step is accepted (where fixed node pairs would
//! shear), and a state that restores it exactly.

use lipjaw::Mat3;
use lipjaw::Vec3;
use lipjaw::contact::{ContactParams, Footprint, SlidingMarginContact};
use lipjaw::fem::ForceContributor;
mod contact_common;
use contact_common::SparseSink;

const H: f64 = 2e-3;

/// A flat master grid of 5 × 3 nodes (2 mm spacing, 4 × 2 quads) in the plane y = 0, normals
/// up, and one slave node (the last) above it at (x, y, z).
fn setup(slave: Vec3) -> (Vec<Vec3>, Vec<[usize; 4]>) {
    let mut x = Vec::new();
    for j in 0..3 {
        for i in 0..5 {
            x.push(Vec3::new(i as f64 * H, 0.0, j as f64 * H));
        }
    }
    let mut quads = Vec::new();
    for j in 0..2 {
        for i in 0..4 {
            let a = j * 5 + i;
            // Counter-clockwise seen from above (+y): (a, a + 5, a + 6, a + 1) has normal +y.
            quads.push([a, a + 5, a + 6, a + 1]);
        }
    }
    x.push(slave);
    (x, quads)
}

fn contact(x: &[Vec3], quads: &[[usize; 4]]) -> SlidingMarginContact {
    let params = ContactParams {
        augmented_lagrangian: false,
        ..ContactParams::default()
    };
    SlidingMarginContact::new(
        "t",
        vec![x.len() - 1],
        &[4e-6],
        quads.to_vec(),
        x,
        params,
        Footprint::Nearest,
    )
}

fn energy_and_sink(c: &mut SlidingMarginContact, x: &[Vec3]) -> (f64, SparseSink) {
    let mut s = SparseSink::default();
    let e = c.add_contributions(x, &mut s);
    (e, s)
}

#[test]
fn the_frozen_projection_has_exact_derivatives() {
    // The slave 0.03 mm into the master between nodes (past the law's quadratic onset, whose
    // end is a kink of the Hessian that a central difference straddling it would blur), over a
    // slightly warped master.
    let (mut x, quads) = setup(Vec3::new(2.7e-3, -3e-5, 1.3e-3));
    x[7].y = 2e-4;
    x[8].y = -1e-4;
    let mut c = contact(&x, &quads);
    let (e0, s) = energy_and_sink(&mut c, &x);
    assert!(e0 > 0.0, "the slave is in contact");
    let d = 1e-9;
    let mut worst_g = 0.0f64;
    let mut worst_h = 0.0f64;
    let scale_g = s.g.values().map(|v| v.norm()).fold(0.0, f64::max);
    let scale_h = s.h.values().map(|m| m.norm()).fold(0.0, f64::max);
    for node in 0..x.len() {
        for k in 0..3 {
            let mut xp = x.clone();
            xp[node][k] += d;
            let mut xm = x.clone();
            xm[node][k] -= d;
            let (ep, sp) = energy_and_sink(&mut c, &xp);
            let (em, sm) = energy_and_sink(&mut c, &xm);
            let g = s.g.get(&node).map_or(0.0, |v| v[k]);
            worst_g = worst_g.max(((ep - em) / (2.0 * d) - g).abs());
            for other in 0..x.len() {
                let gp = sp.g.get(&other).copied().unwrap_or_else(Vec3::zeros);
                let gm = sm.g.get(&other).copied().unwrap_or_else(Vec3::zeros);
                let fd = (gp - gm) / (2.0 * d);
                let h = s.h.get(&(other, node)).copied().unwrap_or_else(Mat3::zeros);
                worst_h = worst_h.max((fd - h.column(k)).norm());
            }
        }
    }
    assert!(
        worst_g < 1e-6 * scale_g,
        "gradient error {worst_g} (scale {scale_g})"
    );
    assert!(
        worst_h < 1e-5 * scale_h,
        "Hessian error {worst_h} (scale {scale_h})"
    );
}

#[test]
fn an_accepted_step_reprojects_a_slave_that_slid_along_the_master() {
    // The master's right half rises by 0.3 mm. The slave starts over the flat left part, then
    // slides 4 mm to the right at 0.1 mm above the raised part: inside it by 0.2 mm.
    let (mut x, quads) = setup(Vec3::new(1.0e-3, 1e-4, 2.0e-3));
    let mut c = contact(&x, &quads);
    for p in x.iter_mut().take(15) {
        if p.x > 4.5e-3 {
            p.y = 3e-4;
        }
    }
    let slave = x.len() - 1;
    x[slave] = Vec3::new(7.0e-3, 4e-4 - 3e-4, 2.0e-3);
    // Within the step the forces keep the frozen projection onto the flat left part, 0.1 mm
    // below the slave: no force yet. The penetration that the step's checks read is measured
    // with a fresh projection: 0.2 mm.
    let (e_frozen, _) = energy_and_sink(&mut c, &x);
    assert_eq!(e_frozen, 0.0);
    let pen = c.max_penetration(&x);
    assert!((pen - 2e-4).abs() < 1e-12, "fresh penetration {pen}");
    // Once the step is accepted the forces act on the raised part.
    c.accept_step(&x);
    let (e_after, s) = energy_and_sink(&mut c, &x);
    assert!(e_after > 0.0);
    assert!(
        s.g[&slave].y < 0.0,
        "the slave is pushed up: {:?}",
        s.g[&slave]
    );
}

#[test]
fn its_state_restores_the_projection() {
    let (x, quads) = setup(Vec3::new(1.0e-3, -2e-5, 2.0e-3));
    let mut c = contact(&x, &quads);
    let saved = c.state();
    let (e0, _) = energy_and_sink(&mut c, &x);
    let mut moved = x.clone();
    let slave = moved.len() - 1;
    moved[slave] = Vec3::new(6.5e-3, -2e-5, 3.0e-3);
    c.accept_step(&moved);
    assert_ne!(c.state(), saved);
    c.set_state(&saved);
    assert_eq!(c.state(), saved);
    let (e1, _) = energy_and_sink(&mut c, &x);
    assert_eq!(e0, e1);
}

#[test]
fn a_mirrored_master_gives_the_mirrored_gap() {
    // Each quad is read as four triangles about its centre, so a slave and its mirror image
    // (x → −x) over a warped quad and its mirror image see the same gap; one fixed diagonal
    // per quad would not.
    let warp = |x: &mut Vec<Vec3>| {
        x[6].y = 3e-4;
        x[7].y = -2e-4;
        x[12].y = 1e-4;
    };
    let (mut x, quads) = setup(Vec3::new(3.1e-3, -1e-5, 2.9e-3));
    warp(&mut x);
    let mirrored: Vec<Vec3> = x.iter().map(|p| Vec3::new(-p.x, p.y, p.z)).collect();
    // Mirroring reverses the winding: reverse each quad to keep its normal up, starting from
    // another corner so that a fixed q0–q2 diagonal would become the other diagonal (and the
    // two gaps would differ).
    let mirrored_quads: Vec<[usize; 4]> = quads.iter().map(|q| [q[1], q[0], q[3], q[2]]).collect();
    let a = contact(&x, &quads).max_penetration(&x);
    let b = contact(&mirrored, &mirrored_quads).max_penetration(&mirrored);
    assert!(a > 0.0);
    assert!((a - b).abs() < 1e-15, "{a} against its mirror image {b}");
}

#[test]
fn outside_every_footprint_a_slave_is_propped_by_the_edge_or_left_free() {
    // The slave 1 mm beyond the master's edge (x = 9 mm; the grid ends at 8 mm), 0.05 mm below
    // its plane: clamped to the edge it is in contact, left free it is not.
    let (x, quads) = setup(Vec3::new(9e-3, -5e-5, 2e-3));
    let params = ContactParams {
        augmented_lagrangian: false,
        ..ContactParams::default()
    };
    let make = |f| SlidingMarginContact::new("t", vec![15], &[4e-6], quads.clone(), &x, params, f);
    assert!((make(Footprint::Nearest).max_penetration(&x) - 5e-5).abs() < 1e-12);
    assert_eq!(make(Footprint::Containing).max_penetration(&x), 0.0);
}
