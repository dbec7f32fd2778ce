//! The search tree is refitted, never rebuilt; multipliers round-trip through state; the fixed
//! sparsity pattern and bad input are handled.

mod contact_common;

use contact_common::{evaluate, plane_grid};
use lipjaw::Vec3;
use lipjaw::contact::{ContactError, ContactParams, ContactSurface, NodeToSurfaceContact};
use lipjaw::fem::ForceContributor;

const MM: f64 = 1e-3;

fn plane_and_node(z: f64) -> (Vec<Vec3>, ContactSurface) {
    let mut x = vec![Vec3::new(5.1 * MM, 6.3 * MM, z)];
    let plane = plane_grid(&mut x, Vec3::zeros(), 4, 4.0 * MM, true);
    (x, plane)
}

#[test]
fn moving_master_is_refitted_not_rebuilt() {
    let (rest, plane) = plane_and_node(0.5 * MM);
    let mut c = NodeToSurfaceContact::new(
        "move",
        vec![0],
        &[1.6e-5],
        &plane,
        &rest,
        ContactParams::default(),
    )
    .unwrap();
    // A fixed master never needs a refit.
    for _ in 0..5 {
        evaluate(&mut c, &rest);
    }
    assert_eq!((c.stats().tree_builds, c.stats().tree_refits), (1, 0));
    // Lift the whole plane by 10 mm in 0.5 mm steps (far beyond the 2 mm search distance of the
    // rest tree): the slave, lifted with it and 0.1 mm under it, must be found every time.
    let mut x = rest.clone();
    for step in 1..=20 {
        let dz = 0.5 * MM * step as f64;
        for (k, p) in x.iter_mut().enumerate() {
            p.z = rest[k].z + dz;
        }
        x[0].z = dz - 0.1 * MM;
        let (_, sink) = evaluate(&mut c, &x);
        assert!(sink.node_grad(0).z < 0.0, "no contact force at step {step}");
        let g = c.gaps(&x)[0].unwrap();
        assert!((g + 0.1 * MM).abs() < 1e-12, "gap {g} at step {step}");
    }
    assert_eq!(c.stats().tree_builds, 1);
    assert_eq!(c.stats().tree_refits, 20);
    // A query with stale boxes (master moved, no refit yet) is still exact: max_penetration
    // inflates the boxes by the drift instead of refitting.
    let mut y = x.clone();
    for p in y.iter_mut().skip(1) {
        p.z += 3.0 * MM;
    }
    y[0].z = x[0].z + 3.0 * MM - 0.05 * MM;
    let pen = c.max_penetration(&y);
    assert!((pen - 0.15 * MM).abs() < 1e-12, "{pen}");
    assert_eq!(c.stats().tree_refits, 20);
}

#[test]
fn multipliers_round_trip_through_state() {
    let (mut x, plane) = plane_and_node(-0.05 * MM);
    let mut a = NodeToSurfaceContact::new(
        "a",
        vec![0],
        &[1.6e-5],
        &plane,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    a.accept_step(&x);
    x[0].z = -0.02 * MM;
    a.accept_step(&x);
    let state = a.state();
    assert_eq!(state.len(), 1);
    assert!(state[0] > 0.0);
    let mut b = NodeToSurfaceContact::new(
        "b",
        vec![0],
        &[1.6e-5],
        &plane,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    assert_ne!(b.state(), state);
    b.set_state(&state);
    assert_eq!(b.state(), state);
    let (ea, sa) = evaluate(&mut a, &x);
    let (eb, sb) = evaluate(&mut b, &x);
    assert_eq!(ea, eb);
    assert_eq!(sa.grad, sb.grad);
    assert_eq!(sa.hess, sb.hess);
    // A wrong-length state is ignored, not applied half-way.
    b.set_state(&[1.0, 2.0]);
    assert_eq!(b.state(), state);
}

#[test]
fn coupling_pattern_covers_the_pair_radius_and_counts_escapes() {
    let (rest, plane) = plane_and_node(0.0);
    let params = ContactParams {
        pair_radius: 3.0 * MM,
        ..ContactParams::default()
    };
    let mut c =
        NodeToSurfaceContact::new("pat", vec![0], &[1.6e-5], &plane, &rest, params).unwrap();
    let mut pairs = Vec::new();
    c.coupling_pairs(&mut pairs);
    // Every declared slave pair involves a master node within radius + one edge (4√2 mm).
    for &(i, j) in &pairs {
        if i == 0 {
            assert!((rest[j] - rest[0]).norm() <= 3.0 * MM + 4.0 * MM * 2f64.sqrt());
        }
    }
    assert!(pairs.iter().any(|&(i, _)| i == 0));
    let mut x = rest.clone();
    x[0].z = -0.05 * MM;
    evaluate(&mut c, &x);
    assert_eq!(c.stats().outside_pattern, 0);
    // Slide 8 mm away: the contact works but its blocks fall outside the pattern.
    x[0].x += 8.0 * MM;
    x[0].y += 6.0 * MM;
    let (_, sink) = evaluate(&mut c, &x);
    assert!(sink.node_grad(0).z < 0.0);
    assert_eq!(c.stats().outside_pattern, 1);
}

#[test]
fn shared_nodes_are_skipped_against_their_own_triangles() {
    // The slave is a vertex of the master surface (a mouth corner): with exclusion it has no
    // contact with its own triangles; without, it sits at zero gap on them.
    let (x, plane_first) = plane_and_node(0.0);
    let corner = 1 + 2 * 5 + 2; // grid node (2, 2)
    let on = NodeToSurfaceContact::new(
        "ex",
        vec![corner],
        &[1e-5],
        &plane_first,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    assert_eq!(on.gaps(&x)[0], None);
    let off = NodeToSurfaceContact::new(
        "noex",
        vec![corner],
        &[1e-5],
        &plane_first,
        &x,
        ContactParams {
            exclude_self: false,
            ..ContactParams::default()
        },
    )
    .unwrap();
    assert_eq!(off.gaps(&x)[0], Some(0.0));
}

#[test]
fn bad_input_is_rejected_with_a_named_cause() {
    let (x, plane) = plane_and_node(0.0);
    let p = ContactParams::default();
    let err = |r: Result<NodeToSurfaceContact, ContactError>| r.err().unwrap();
    let e = err(NodeToSurfaceContact::new(
        "e",
        vec![0],
        &[1e-5],
        &plane,
        &x,
        ContactParams { penalty: -1.0, ..p },
    ));
    assert!(e.to_string().contains("penalty"), "{e}");
    let e = err(NodeToSurfaceContact::new("e", vec![0], &[], &plane, &x, p));
    assert_eq!(
        e,
        ContactError::AreaCount {
            slaves: 1,
            areas: 0
        }
    );
    let e = err(NodeToSurfaceContact::new(
        "e",
        vec![0],
        &[f64::NAN],
        &plane,
        &x,
        p,
    ));
    assert!(matches!(e, ContactError::BadArea { slave: 0, .. }));
    let e = err(NodeToSurfaceContact::new(
        "e",
        vec![999],
        &[1e-5],
        &plane,
        &x,
        p,
    ));
    assert!(matches!(e, ContactError::NodeOutOfRange { .. }));
    let bad = ContactSurface::from_triangles(vec![[1, 2, 2]]);
    let e = err(NodeToSurfaceContact::new(
        "e",
        vec![0],
        &[1e-5],
        &bad,
        &x,
        p,
    ));
    assert_eq!(e, ContactError::DegenerateTriangle { triangle: 0 });
    let e = err(NodeToSurfaceContact::new(
        "e",
        vec![0],
        &[1e-5],
        &ContactSurface::from_triangles(vec![]),
        &x,
        p,
    ));
    assert_eq!(e, ContactError::EmptyMaster);
}
