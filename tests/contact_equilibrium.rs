//! Contact equilibria solved with a small Newton loop on the contact tangent (no FE engine):
//! a node pressed on a rigid plane, a node set pressed on a spring-supported surface, and two
//! deformable surfaces pressed together (two-pass), each with augmented-Lagrangian updates.

mod contact_common;

use contact_common::{SpringSystem, evaluate, plane_grid};
use lipjaw::Vec3;
use lipjaw::contact::{ContactParams, NodeToSurfaceContact, TwoPassContact};
use lipjaw::fem::ForceContributor;

const MM: f64 = 1e-3;

/// Newton to equilibrium, then a multiplier update; `steps` times. Returns Newton iterations
/// of each step.
fn augmented_steps(
    sys: &SpringSystem,
    c: &mut dyn ForceContributor,
    x: &mut [Vec3],
    steps: usize,
) -> Vec<usize> {
    (0..steps)
        .map(|_| {
            let it = sys.solve(c, x, 1e-10);
            c.accept_step(x);
            it
        })
        .collect()
}

#[test]
fn node_pressed_on_rigid_plane_carries_the_load_with_small_penetration() {
    // Rigid plane z = 0: 4×4 quads of 4 mm on fixed nodes. Slave node 0 on a 100 N/m spring
    // anchored on the plane, pushed down by 0.2 N.
    // Starts touching: the engine's small steps never jump from far above to deep below.
    let mut x = vec![Vec3::new(5.1 * MM, 6.3 * MM, 0.0)];
    let plane = plane_grid(&mut x, Vec3::zeros(), 4, 4.0 * MM, true);
    let n = x.len();
    let load = 0.2;
    let k_spring = 100.0;
    let mut sys = SpringSystem {
        anchors: x.clone(),
        springs: vec![Vec3::zeros(); n],
        loads: vec![Vec3::zeros(); n],
        fixed: vec![true; n],
    };
    sys.anchors[0].z = 0.0;
    sys.springs[0] = Vec3::repeat(k_spring);
    sys.loads[0] = Vec3::new(0.0, 0.0, -load);
    sys.fixed[0] = false;
    let area = 16.0 * MM * MM;
    let mut c = NodeToSurfaceContact::new(
        "plane",
        vec![0],
        &[area],
        &plane,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    let its = augmented_steps(&sys, &mut c, &mut x, 1);
    // Pure penalty, first step: penetration F/(k_s + k_spring) (the onset is passed).
    let k_s = ContactParams::default().penalty * area;
    let first = c.max_penetration(&x);
    assert!(
        (first - load / (k_s + k_spring)).abs() < 1e-3 * first,
        "{first}"
    );
    let its2 = augmented_steps(&sys, &mut c, &mut x, 8);
    let pen = c.max_penetration(&x);
    let force = c.normal_forces(&x)[0];
    println!(
        "Newton its {its:?} {its2:?}; penetration {:.3e} mm; force {force:.6} N",
        pen / MM
    );
    assert!(pen <= 0.1 * MM, "penetration {pen}");
    assert!(
        pen < 0.01 * first,
        "AL did not reduce penetration: {pen} vs {first}"
    );
    assert!(
        (force - load).abs() <= 0.01 * load,
        "contact force {force} vs load {load}"
    );
    // The equilibrium force from the gradient is the same force.
    let (_, sink) = evaluate(&mut c, &x);
    assert!((sink.node_grad(0).z + force).abs() < 1e-9);
    // Quadratic convergence of the consistent tangent: few iterations per step.
    assert!(its.iter().chain(&its2).all(|&i| i <= 8), "{its:?} {its2:?}");
}

#[test]
fn node_set_on_spring_supported_surface_balances_forces() {
    // Master: 5×5 node grid (4 mm) at z = 0, each node on a 200 N/m normal spring (a deformable
    // surface; stiff lateral springs stand in for the in-plane stiffness a continuum has, which
    // a bare node-spring membrane lacks). Slaves: a 3×3 set on it, off the master vertices, each
    // on a weak normal spring (held laterally) and pushed down by 0.05 N.
    let mut x = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            x.push(Vec3::new(
                (4.7 + 3.1 * i as f64) * MM,
                (5.3 + 2.9 * j as f64) * MM,
                0.0,
            ));
        }
    }
    let slaves: Vec<usize> = (0..9).collect();
    let master = plane_grid(&mut x, Vec3::zeros(), 5, 4.0 * MM, true);
    let n = x.len();
    let mut sys = SpringSystem {
        anchors: x.clone(),
        springs: vec![Vec3::new(1e3, 1e3, 200.0); n],
        loads: vec![Vec3::zeros(); n],
        fixed: vec![false; n],
    };
    for &s in &slaves {
        sys.springs[s] = Vec3::new(1e3, 1e3, 5.0);
        sys.anchors[s].z = 0.0;
        sys.loads[s] = Vec3::new(0.0, 0.0, -0.05);
    }
    let areas = vec![9.0 * MM * MM; 9];
    let mut c = NodeToSurfaceContact::new(
        "set",
        slaves.clone(),
        &areas,
        &master,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    let its = augmented_steps(&sys, &mut c, &mut x, 10);
    println!("Newton its {its:?}");
    let (_, sink) = evaluate(&mut c, &x);
    let on_slaves: Vec3 = slaves.iter().map(|&s| sink.node_grad(s)).sum();
    let on_masters: Vec3 = (9..n).map(|m| sink.node_grad(m)).sum();
    println!("sum on slaves {on_slaves:?}, on masters {on_masters:?}");
    assert!(on_slaves.norm() > 0.4, "contact is not carrying the load");
    assert!((on_slaves + on_masters).norm() <= 1e-12 * on_slaves.norm());
    // The master springs carry the whole load (minus the slaves' own weak springs).
    let reaction: f64 = (9..n).map(|m| sys.spring_force(&x, m).z).sum();
    let slave_springs: f64 = slaves.iter().map(|&s| -sys.spring_force(&x, s).z).sum();
    let load = 0.45;
    assert!(
        (reaction - (load + slave_springs)).abs() <= 0.01 * load,
        "{reaction}"
    );
    let contact_force: f64 = c.normal_forces(&x).iter().sum();
    assert!(
        (contact_force - (load + slave_springs)).abs() <= 0.01 * load,
        "{contact_force}"
    );
    // Penetration relative to the deformed master.
    let pen = c.max_penetration(&x);
    assert!(pen <= 0.1 * MM, "penetration {pen}");
}

#[test]
fn two_deformable_surfaces_pressed_together_two_pass() {
    // Lower surface: 4×4 grid facing up on springs. Upper surface: a 3×3 grid facing down,
    // shifted so nodes do not coincide, pushed down by 0.04 N per node.
    let mut x = Vec::new();
    let lower = plane_grid(&mut x, Vec3::zeros(), 4, 4.0 * MM, true);
    let n_lower = x.len();
    let upper = plane_grid(
        &mut x,
        Vec3::new(2.3 * MM, 2.9 * MM, 0.0),
        3,
        3.5 * MM,
        false,
    );
    let n = x.len();
    let mut sys = SpringSystem {
        anchors: x.clone(),
        springs: vec![Vec3::new(1e3, 1e3, 100.0); n],
        loads: vec![Vec3::zeros(); n],
        fixed: vec![false; n],
    };
    for u in n_lower..n {
        sys.springs[u] = Vec3::new(1e3, 1e3, 2.0);
        sys.anchors[u].z = 0.0;
        sys.loads[u] = Vec3::new(0.0, 0.0, -0.04);
    }
    let mut c = TwoPassContact::new("lips", &upper, &lower, &x, ContactParams::default()).unwrap();
    augmented_steps(&sys, &mut c, &mut x, 12);
    let (_, sink) = evaluate(&mut c, &x);
    let on_upper: Vec3 = (n_lower..n).map(|m| sink.node_grad(m)).sum();
    let on_lower: Vec3 = (0..n_lower).map(|m| sink.node_grad(m)).sum();
    assert!((on_upper + on_lower).norm() <= 1e-12 * on_upper.norm());
    let load = 0.04 * (n - n_lower) as f64;
    let reaction: f64 = (0..n_lower).map(|m| sys.spring_force(&x, m).z).sum();
    let upper_springs: f64 = (n_lower..n).map(|u| -sys.spring_force(&x, u).z).sum();
    println!(
        "reaction {reaction}, load {load}, own springs {upper_springs}, pen {:.3e} mm",
        c.max_penetration(&x) / MM
    );
    assert!((reaction - (load + upper_springs)).abs() <= 0.01 * load);
    // What the two passes transmit is what the lower springs carry.
    let (pa, pb) = c.passes();
    let transmitted: f64 =
        pa.normal_forces(&x).iter().sum::<f64>() + pb.normal_forces(&x).iter().sum::<f64>();
    assert!(
        (transmitted - reaction).abs() <= 0.01 * load,
        "{transmitted} vs {reaction}"
    );
    assert!(transmitted > 0.9 * load);
    assert!(c.max_penetration(&x) <= 0.1 * MM);
    // The per-point depths (for the solver's per-point increase bound): one per slave of each
    // pass, their largest the contact's largest.
    let p = c.penetrations(&x);
    assert_eq!(p.len(), pa.gaps(&x).len() + pb.gaps(&x).len());
    let deepest = p.iter().fold(0.0f64, |m, &d| m.max(d));
    assert_eq!(deepest, c.max_penetration(&x));
    assert!(p.iter().filter(|&&d| d > 0.0).count() > 1, "{p:?}");
}

#[test]
fn separated_surfaces_exert_no_force() {
    let mut x = vec![Vec3::new(5.0 * MM, 5.0 * MM, 0.05 * MM)];
    let plane = plane_grid(&mut x, Vec3::zeros(), 4, 4.0 * MM, true);
    let mut c = NodeToSurfaceContact::new(
        "gap",
        vec![0],
        &[1e-5],
        &plane,
        &x,
        ContactParams::default(),
    )
    .unwrap();
    let (e, sink) = evaluate(&mut c, &x);
    assert_eq!(e, 0.0);
    assert_eq!(sink.gradient_writes + sink.hessian_writes, 0);
    assert_eq!(c.max_penetration(&x), 0.0);
    assert_eq!(c.gaps(&x)[0].map(|g| (g / MM * 1e6).round()), Some(0.05e6));
    // Beyond the search distance there is no candidate at all.
    let mut far = x.clone();
    far[0].z = 3.0 * MM;
    assert_eq!(c.gaps(&far)[0], None);
    // Behind a vanishing multiplier, the force starts only inside the onset band.
    x[0].z = 0.011 * MM;
    assert_eq!(evaluate(&mut c, &x).1.gradient_writes, 0);
    x[0].z = 0.009 * MM;
    assert!(evaluate(&mut c, &x).1.gradient_writes > 0);
}
