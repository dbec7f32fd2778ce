//! Assembly with constraints, rigid attachments and contributors; bad input; dynamics energy.

use lipjaw::config::{IntegrationMode, MassKind, SolverSettings};
use lipjaw::fem::{
    ElementMaterial, ElementMuscle, ForceContributor, GradientSink, Model, ModelError, ModelSpec,
    NodeConstraint, Regime, StepError, StepReport,
};
use lipjaw::material::{MuscleMaterial, TissueMaterial};
use lipjaw::mesh::HexMesh;
use lipjaw::rigid::RigidBodyDofs;
use lipjaw::{Mat3, Vec3};

/// Test body: translation q0 along x plus rotation q1 about the z axis through `pivot`, with a
/// spring–damper to its rest coordinates and a gravity-like constant force.
struct SliderPendulum {
    pivot: Vec3,
    k: f64,
    c: f64,
}

impl RigidBodyDofs for SliderPendulum {
    fn n_dofs(&self) -> usize {
        2
    }
    fn rest_coordinates(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn map_point(&self, q: &[f64], x: &Vec3, jac: &mut [Vec3], hess: &mut [Vec3]) -> Vec3 {
        let r = x - self.pivot;
        let (s, c) = q[1].sin_cos();
        let rot = Vec3::new(c * r.x - s * r.y, s * r.x + c * r.y, r.z);
        let drot = Vec3::new(-s * r.x - c * r.y, c * r.x - s * r.y, 0.0);
        let ddrot = Vec3::new(-rot.x, -rot.y, 0.0);
        jac[0] = Vec3::new(1.0, 0.0, 0.0);
        jac[1] = drot;
        hess[0] = Vec3::zeros();
        hess[1] = Vec3::zeros();
        hess[2] = Vec3::zeros();
        hess[3] = ddrot;
        self.pivot + Vec3::new(q[0], 0.0, 0.0) + rot
    }
    fn mass_matrix(&self, q: &[f64], out: &mut [f64]) {
        // Configuration-dependent, as a slider carrying a pendulum's is (m l cos θ coupling), so
        // that the tangent needs ∂M/∂q · acceleration.
        let m01 = 5e-4 * q[1].cos();
        out.copy_from_slice(&[0.05, m01, m01, 2e-5]);
    }
    fn applied_forces(
        &self,
        q: &[f64],
        qd: &[f64],
        _t: f64,
        f: &mut [f64],
        dq: &mut [f64],
        dqd: &mut [f64],
    ) {
        // A nonlinear spring on the angle (k sin q1) so ∂Q/∂q is not constant.
        f[0] = -self.k * q[0] - self.c * qd[0] + 0.01;
        f[1] = -1e-3 * self.k * q[1].sin() - self.c * 1e-4 * qd[1];
        dq.copy_from_slice(&[-self.k, 0.0, 0.0, -1e-3 * self.k * q[1].cos()]);
        dqd.copy_from_slice(&[-self.c, 0.0, 0.0, -self.c * 1e-4]);
    }
}

/// A spring between two nodes with rest length l0, and a node-to-plane penalty: exercises the
/// contributor path including coupling pairs and a node belonging to no element.
struct Spring {
    i: usize,
    j: usize,
    k: f64,
    l0: f64,
}

impl ForceContributor for Spring {
    fn coupling_pairs(&self, out: &mut Vec<(usize, usize)>) {
        out.push((self.i, self.j));
    }
    fn add_contributions(&mut self, x: &[Vec3], sink: &mut dyn GradientSink) -> f64 {
        let d = x[self.j] - x[self.i];
        let l = d.norm();
        let n = d / l;
        let g = n * (self.k * (l - self.l0));
        sink.add_gradient(self.j, g);
        sink.add_gradient(self.i, -g);
        let nn = n * n.transpose();
        let h = nn * self.k + (Mat3::identity() - nn) * (self.k * (l - self.l0) / l);
        sink.add_hessian(self.i, self.i, &h);
        sink.add_hessian(self.j, self.j, &h);
        sink.add_hessian(self.i, self.j, &(-h));
        sink.add_hessian(self.j, self.i, &(-h));
        0.5 * self.k * (l - self.l0).powi(2)
    }
    fn accept_step(&mut self, _x: &[Vec3]) {}
    fn state(&self) -> Vec<f64> {
        vec![]
    }
    fn set_state(&mut self, _s: &[f64]) {}
    fn max_penetration(&self, _x: &[Vec3]) -> f64 {
        0.0
    }
    fn name(&self) -> &str {
        "spring"
    }
}

fn block_spec(n: [usize; 3]) -> ModelSpec {
    let mesh = HexMesh::structured_box(Vec3::new(0.01, 0.006, 0.004), n);
    ModelSpec::new(
        mesh,
        ElementMaterial {
            tissue: TissueMaterial::default(),
            muscle: None,
        },
    )
}

/// Coupled model: bottom face attached to the slider–pendulum, one node fixed, one Dirichlet,
/// a spring to an extra element-free node attached to the body, muscle elements.
fn coupled_model(mass: MassKind) -> Model {
    coupled_model_b(mass, 0.055)
}

fn coupled_model_b(mass: MassKind, beta: f64) -> Model {
    coupled_model_damping(mass, beta, false)
}

/// `damping_positive_part`: whether the β term's K⁰ is each element tangent's positive part.
fn coupled_model_damping(mass: MassKind, beta: f64, damping_positive_part: bool) -> Model {
    let mut spec = block_spec([3, 2, 2]);
    // An extra node belonging to no element, attached to the body (a rigid-surface node).
    spec.mesh.nodes.push(Vec3::new(0.012, -0.002, 0.001));
    spec.constraints.push(NodeConstraint::Free);
    let extra = spec.mesh.nodes.len() - 1;
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.y.abs() < 1e-12 || i == extra {
            spec.constraints[i] = NodeConstraint::Attached { body: 0, rest: *x };
        }
    }
    spec.constraints[20] = NodeConstraint::Fixed;
    spec.constraints[30] = NodeConstraint::Dirichlet([false, true, false]);
    spec.bodies.push(Box::new(SliderPendulum {
        pivot: Vec3::new(0.0, -0.01, 0.0),
        k: 50.0,
        c: 0.3,
    }));
    let top = spec.mesh.nodes.len() - 2; // the (3,2,2) corner node
    spec.contributors.push(Box::new(Spring {
        i: top,
        j: extra,
        k: 20.0,
        l0: 0.004,
    }));
    for (e, m) in spec.materials.iter_mut().enumerate() {
        if e % 2 == 0 {
            m.muscle = Some(ElementMuscle {
                law: MuscleMaterial::default(),
                fibre: Vec3::new(1.0, 0.5, 0.0),
                activation_index: e % 3,
            });
        }
    }
    spec.n_activations = 3;
    spec.rayleigh_alpha = 19.0;
    spec.rayleigh_beta = beta;
    spec.damping_positive_part = damping_positive_part;
    spec.gravity = Vec3::new(0.0, -9.81, 0.0);
    spec.settings.mass = mass;
    let mut m = Model::new(spec).unwrap();
    for i in 0..3 {
        m.set_activation(i, 0.1 * (i + 1) as f64).unwrap();
    }
    m
}

fn check_tangent(model: &mut Model, regime: Regime) {
    let mut u = Vec::new();
    model.unknowns(&mut u);
    // Perturb away from rest so every term is active.
    let n = u.len();
    let mut u0 = u.clone();
    for (k, v) in u0.iter_mut().enumerate() {
        *v += 2e-4 * ((k as f64 * 0.7).sin());
    }
    let b0 = model.body_dof_start(0);
    u0[b0] = 3e-4;
    u0[b0 + 1] = 0.05;
    model.set_unknowns(&u0).unwrap();
    model.evaluate(regime, true).unwrap();
    let a: Vec<f64> = (0..n * n)
        .map(|k| model.matrix_entry(k / n, k % n))
        .collect();
    let amax = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let h = 1e-8;
    let mut fd = vec![0.0; n * n];
    for c in 0..n {
        let mut up = u0.clone();
        up[c] += h;
        model.set_unknowns(&up).unwrap();
        let rp = model.evaluate(regime, false).unwrap().to_vec();
        let mut um = u0.clone();
        um[c] -= h;
        model.set_unknowns(&um).unwrap();
        let rm = model.evaluate(regime, false).unwrap().to_vec();
        for r in 0..n {
            fd[r * n + c] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    // The solver is symmetric, and the body's inertia term ∂M/∂q · acceleration is not: the
    // matrix must be the Jacobian's symmetric part (every other term is symmetric itself).
    let mut worst = 0.0f64;
    for r in 0..n {
        for c in 0..n {
            let sym = 0.5 * (fd[r * n + c] + fd[c * n + r]);
            worst = worst.max((sym - a[r * n + c]).abs());
        }
    }
    assert!(
        worst <= 1e-8 * amax,
        "coupled tangent error {worst:e} of {amax:e} ({regime:?})"
    );
    model.set_unknowns(&u).unwrap();
}

#[test]
fn coupled_rigid_body_tangent_matches_finite_differences_static() {
    let mut m = coupled_model(MassKind::Lumped);
    check_tangent(&mut m, Regime::Static);
}

#[test]
fn coupled_rigid_body_tangent_matches_finite_differences_dynamic() {
    // Backward-Euler residual with inertia (lumped and consistent), Rayleigh α and β (β K⁰ frozen
    // at the step's first iterate), body inertia and damping, spring contributor, muscle.
    for mass in [MassKind::Lumped, MassKind::Consistent] {
        let mut m = coupled_model(mass);
        check_tangent(&mut m, Regime::Dynamic { h: 0.005 });
    }
}

#[test]
fn positive_part_damping_keeps_the_tangent_exact_and_changes_the_damping() {
    // With K⁰ the positive part of each element's tangent the backward-Euler Jacobian is still
    // exact (the system matrix keeps the full tangent), and the damping force differs from the
    // full tangent's once the muscles' stress makes an element tangent indefinite.
    for mass in [MassKind::Lumped, MassKind::Consistent] {
        let mut m = coupled_model_damping(mass, 0.055, true);
        check_tangent(&mut m, Regime::Dynamic { h: 0.005 });
    }
    let step = |positive_part: bool, activation: f64| -> Vec<Vec3> {
        let mut m = coupled_model_damping(MassKind::Lumped, 0.055, positive_part);
        for i in 0..3 {
            m.set_activation(i, activation).unwrap();
        }
        for _ in 0..4 {
            m.step(0.005).unwrap();
        }
        m.positions().to_vec()
    };
    let moved = |activation: f64| {
        step(false, activation)
            .iter()
            .zip(&step(true, activation))
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
    };
    // The muscles' stress matters most, but gravity's pressure alone already makes some
    // element tangents indefinite.
    let (active, idle) = (moved(1.0), moved(0.0));
    eprintln!(
        "positive-part damping moves the nodes by {active:.3e} m (activation 1), {idle:.3e} m (0)"
    );
    assert!(active > 10.0 * idle && idle > 0.0, "{active} m, {idle} m");
}

#[test]
fn coupled_model_steps_and_restores_bit_exactly() {
    let mut m = coupled_model(MassKind::Lumped);
    m.set_settings(SolverSettings {
        mode: IntegrationMode::FullNewton,
        ..*m.settings()
    })
    .unwrap();
    for _ in 0..3 {
        m.step(0.005).unwrap();
    }
    let saved = m.save_state();
    let r1 = m.step(0.005).unwrap();
    let x1 = m.positions().to_vec();
    let q1 = m.body_coordinates(0).to_vec();
    m.restore_state(&saved).unwrap();
    let r2 = m.step(0.005).unwrap();
    assert_eq!(r1.newton_iterations, r2.newton_iterations);
    assert_eq!(x1, m.positions());
    assert_eq!(q1, m.body_coordinates(0));
    assert!(m.body_coordinates(0)[1].abs() > 0.0, "the body moved");
    let c = m.counters();
    assert!(c.factorizations > 0 && c.dofs == m.dofs() && c.assemble_s > 0.0);
}

#[test]
fn bad_input_is_rejected_with_names() {
    // Inverted reference element.
    let mut spec = block_spec([2, 1, 1]);
    let el = spec.mesh.elements[1];
    spec.mesh.elements[1] = [el[4], el[5], el[6], el[7], el[0], el[1], el[2], el[3]];
    match Model::new(spec) {
        Err(ModelError::BadElement { element: 1, .. }) => {}
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted an inverted element"),
    }
    // Degenerate element: a collapsed face.
    let mut spec = block_spec([2, 1, 1]);
    let el = spec.mesh.elements[0];
    for k in [4, 5, 6, 7] {
        spec.mesh.nodes[el[k]] = spec.mesh.nodes[el[k - 4]];
    }
    match Model::new(spec) {
        Err(ModelError::BadElement { element: 0, reason }) => {
            assert!(reason.contains("degenerate") || reason.contains("inverted"))
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted a degenerate element"),
    }
    // Non-positive material constant.
    let mut spec = block_spec([2, 1, 1]);
    spec.materials[1].tissue.bulk_modulus = 0.0;
    match Model::new(spec) {
        Err(ModelError::Material { element: 1, error }) => {
            assert_eq!(error.parameter, "tissue.bulk_modulus")
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted κ = 0"),
    }
    let mut spec = block_spec([2, 1, 1]);
    spec.density = -1.0;
    assert!(
        matches!(Model::new(spec), Err(ModelError::Parameter { name, .. }) if name == "density")
    );
    // Node index out of range.
    let mut spec = block_spec([2, 1, 1]);
    spec.mesh.elements[0][3] = 999;
    assert!(matches!(
        Model::new(spec),
        Err(ModelError::NodeIndex {
            element: 0,
            node: 999
        })
    ));
    // Non-finite load and activation.
    let mut m = Model::new(block_spec([2, 1, 1])).unwrap();
    let e = m
        .set_nodal_force(3, Vec3::new(f64::NAN, 0.0, 0.0))
        .unwrap_err();
    assert!(e.to_string().contains("node 3"), "{e}");
    assert!(m.set_gravity(Vec3::new(0.0, f64::INFINITY, 0.0)).is_err());
    assert!(m.set_activation(0, 0.5).is_err()); // no activations declared
    assert!(matches!(m.step(-1.0), Err(StepError::Input { .. })));
}

#[test]
fn inverted_step_is_rejected_and_rolled_back() {
    // A violently prescribed motion that must invert the elements: the step fails after the
    // deepest halving and the state is exactly the one before the call.
    let mut spec = block_spec([2, 1, 1]);
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x < 1e-12 || x.x > 0.01 - 1e-12 {
            spec.constraints[i] = NodeConstraint::Fixed;
        }
    }
    spec.settings.max_substep_depth = 2;
    let mut m = Model::new(spec).unwrap();
    let before = m.save_state();
    for i in 0..m.n_nodes() {
        if m.rest_positions()[i].x > 0.01 - 1e-12 {
            let p = m.rest_positions()[i] - Vec3::new(0.015, 0.0, 0.0);
            m.set_prescribed_position(i, p).unwrap();
        }
    }
    let err = m.step(0.005).unwrap_err();
    assert!(matches!(err, StepError::ElementInverted { .. }), "{err}");
    let mut after = m.save_state();
    after.prescribed = before.prescribed.clone();
    assert_eq!(after, before);
}

fn released_block(alpha: f64, beta: f64, mode: IntegrationMode, density: f64) -> Model {
    let mut spec = block_spec([4, 2, 2]);
    spec.density = density;
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x < 1e-12 {
            spec.constraints[i] = NodeConstraint::Fixed;
        }
    }
    spec.rayleigh_alpha = alpha;
    spec.rayleigh_beta = beta;
    spec.settings.mode = mode;
    spec.settings.tolerance = 1e-10;
    let mut m = Model::new(spec).unwrap();
    // Released from a bent shape (y displacement quadratic in x), at rest.
    let x: Vec<Vec3> = m
        .rest_positions()
        .iter()
        .map(|p| p + Vec3::new(0.0, 0.02 * (p.x / 0.01).powi(2) * 0.01 * 10.0 * 0.1, 0.0))
        .collect();
    let v = vec![Vec3::zeros(); x.len()];
    m.set_positions_velocities(&x, &v).unwrap();
    m
}

fn total_energy(m: &mut Model) -> f64 {
    let mut th = Vec::new();
    m.potential_energy(&mut th).unwrap() + m.kinetic_energy()
}

#[test]
fn damped_block_loses_energy_monotonically() {
    for mode in [
        IntegrationMode::LinearlyImplicit,
        IntegrationMode::FullNewton,
    ] {
        let mut m = released_block(19.0, 0.055, mode, 1040.0);
        let mut e_prev = total_energy(&mut m);
        let e0 = e_prev;
        for _ in 0..40 {
            m.step(0.005).unwrap();
            let e = total_energy(&mut m);
            assert!(
                e <= e_prev * (1.0 + 1e-12),
                "energy rose: {e} > {e_prev} ({mode:?})"
            );
            e_prev = e;
        }
        assert!(
            e_prev < 0.5 * e0,
            "damping removed too little: {e_prev} of {e0}"
        );
    }
}

#[test]
fn undamped_energy_bound_shrinks_with_the_step() {
    // Backward Euler is dissipative: without damping the energy stays below its initial value
    // and the loss over a fixed time falls as the step is refined.
    // A heavy block (ρ = 1e5 kg/m³) so that the step resolves the oscillation (ω h ≪ 1).
    let t_end: f64 = 0.02;
    let mut losses = Vec::new();
    for &h in &[0.001, 0.0005, 0.00025] {
        let mut m = released_block(0.0, 0.0, IntegrationMode::FullNewton, 1e5);
        let e0 = total_energy(&mut m);
        let mut worst = 0.0f64;
        let steps = (t_end / h).round() as usize;
        for _ in 0..steps {
            m.step(h).unwrap();
            let e = total_energy(&mut m);
            assert!(e <= e0 * (1.0 + 1e-9), "energy exceeded its initial value");
            worst = worst.max((e0 - e) / e0);
        }
        losses.push(worst);
    }
    println!("undamped energy loss over {t_end} s for h = 1, 0.5, 0.25 ms: {losses:?}");
    assert!(
        losses[1] < 0.8 * losses[0] && losses[2] < 0.8 * losses[1],
        "{losses:?}"
    );
}

#[test]
fn singular_system_gives_a_clear_error() {
    // A free node that belongs to no element and feels nothing: static stiffness is zero there.
    let mut spec = block_spec([1, 1, 1]);
    spec.mesh.nodes.push(Vec3::new(0.05, 0.0, 0.0));
    spec.constraints.push(NodeConstraint::Free);
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x < 1e-12 {
            spec.constraints[i] = NodeConstraint::Fixed;
        }
    }
    let mut m = Model::new(spec).unwrap();
    m.set_nodal_force(4 + 1, Vec3::new(1e-4, 0.0, 0.0)).unwrap();
    let err = m.solve_static(1, &mut |_, _| Ok(())).unwrap_err();
    assert!(
        matches!(
            err,
            StepError::Linear(lipjaw::fem::linsolve::LinearSolveError::Singular { .. })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("singular"));
}

/// A compressible block (κ = 4 c10) squeezed by 20 % along x between its end faces (the far end
/// moved in x only, sliding in y and z), stepped with 20 ms backward-Euler steps to rest.
fn squeezed_block(kappa: f64, mode: IntegrationMode, augmentations: usize) -> Model {
    let mut spec = block_spec([4, 2, 2]);
    spec.materials = vec![
        ElementMaterial {
            tissue: TissueMaterial {
                bulk_modulus: kappa,
                ..Default::default()
            },
            muscle: None,
        };
        spec.mesh.elements.len()
    ];
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x < 1e-12 {
            spec.constraints[i] = NodeConstraint::Fixed;
        } else if x.x > 0.01 - 1e-12 {
            spec.constraints[i] = NodeConstraint::Dirichlet([true, false, false]);
        }
    }
    spec.rayleigh_alpha = 19.0;
    spec.settings.mode = mode;
    spec.settings.tolerance = 1e-9;
    spec.settings.volume_augmentations = augmentations;
    spec.settings.volume_tolerance = 1e-4;
    // The 2 mm squeeze is a step input, which the local error control halves. With its default
    // of 0.2 mm (session 11) the runs end 3 mm apart (measured; 0.5 mm left them together),
    // which says nothing about the volume constraint. Off, as in the other mechanism tests.
    spec.settings.max_step_error = f64::INFINITY;
    let mut m = Model::new(spec).unwrap();
    let ends: Vec<usize> = (0..m.n_nodes())
        .filter(|&i| m.rest_positions()[i].x > 0.01 - 1e-12)
        .collect();
    for &i in &ends {
        let p = m.rest_positions()[i];
        m.set_prescribed_position(i, Vec3::new(0.008, p.y, p.z))
            .unwrap();
    }
    m
}

fn run_to_rest(m: &mut Model) -> StepReport {
    let mut last = None;
    for _ in 0..25 {
        last = Some(m.step(0.02).unwrap());
    }
    last.unwrap()
}

/// The augmented-Lagrangian volume constraint: on a compressible block (κ = 4 c10, where the
/// penalty alone lets the squeezed elements lose volume), the multiplier updates bring every
/// element's |V/V₀ − 1| under the tolerance, in both integration modes, and the deformed shape
/// approaches that of a nearly incompressible penalty (κ = 1e7 Pa, 4000 c10) — the hard constraint's
/// solution; the plain penalty run with the same κ is much farther from it.
#[test]
fn augmented_lagrangian_enforces_the_volume_constraint() {
    let mut stiff = squeezed_block(1e7, IntegrationMode::FullNewton, 0);
    let r_stiff = run_to_rest(&mut stiff);
    eprintln!("κ = 1e7: |V/V0 - 1| = {:.2e}", r_stiff.max_volume_change);
    let distance = |m: &Model| {
        m.positions()
            .iter()
            .zip(stiff.positions())
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
    };
    let mut soft = squeezed_block(1e4, IntegrationMode::FullNewton, 0);
    let r_soft = run_to_rest(&mut soft);
    assert!(
        r_soft.max_volume_change > 0.02,
        "the soft block keeps its volume: {}",
        r_soft.max_volume_change
    );
    assert!(soft.volume_multipliers().iter().all(|&l| l == 0.0));
    let d_soft = distance(&soft);
    for mode in [
        IntegrationMode::FullNewton,
        IntegrationMode::LinearlyImplicit,
    ] {
        let mut hard = squeezed_block(1e4, mode, 50);
        let r = run_to_rest(&mut hard);
        assert!(
            r.max_volume_change <= 1e-4,
            "{mode:?}: |V/V0 - 1| = {}",
            r.max_volume_change
        );
        assert!(hard.volume_multipliers().iter().any(|&l| l.abs() > 100.0));
        let d = distance(&hard);
        eprintln!(
            "{mode:?}: |V/V0 - 1| = {:.2e}, {d:.2e} m from κ = 1e7 (soft {d_soft:.2e} m, |V/V0 - 1| = {:.2e})",
            r.max_volume_change, r_soft.max_volume_change
        );
        assert!(
            d < 0.01 * d_soft && d < 2e-6,
            "{mode:?}: {d} m from the κ = 1e7 shape (soft: {d_soft} m)"
        );
    }
}

/// The multipliers are state: saved, restored, and a restored run continues bit for bit.
#[test]
fn volume_multipliers_are_saved_and_restored() {
    let mut m = squeezed_block(1e4, IntegrationMode::LinearlyImplicit, 20);
    for _ in 0..3 {
        m.step(0.02).unwrap();
    }
    let s = m.save_state();
    assert!(s.volume_multipliers.iter().any(|&l| l != 0.0));
    m.step(0.02).unwrap();
    let after = m.save_state();
    m.restore_state(&s).unwrap();
    assert_eq!(m.volume_multipliers(), &s.volume_multipliers[..]);
    m.step(0.02).unwrap();
    assert_eq!(m.save_state(), after);
}

/// A block falling onto fixed points just under its bottom face, node against node (the lip–lip
/// contact's law): 10 ms linearly implicit steps with the given contact iterations. Returns the
/// reports of the steps and the deepest penetration (m) over the accepted states.
fn block_landing(contact_iterations: usize) -> (Vec<StepReport>, f64) {
    use lipjaw::contact::{ContactParams, PairedNodeContact};
    let mut spec = block_spec([4, 2, 2]);
    // The floor: one fixed, element-free node 0.02 mm under each bottom-face node.
    let bottom: Vec<usize> = (0..spec.mesh.nodes.len())
        .filter(|&i| spec.mesh.nodes[i].y.abs() < 1e-12)
        .collect();
    let block_nodes = spec.mesh.nodes.len();
    let mut pairs = Vec::new();
    for &i in &bottom {
        let p = spec.mesh.nodes[i] - Vec3::new(0.0, 2e-5, 0.0);
        spec.mesh.nodes.push(p);
        spec.constraints.push(NodeConstraint::Fixed);
        pairs.push((i, spec.mesh.nodes.len() - 1));
    }
    let areas = vec![0.01 * 0.004 / bottom.len() as f64; pairs.len()];
    spec.contributors.push(Box::new(PairedNodeContact::new(
        "floor",
        pairs.clone(),
        &areas,
        ContactParams::default(),
    )));
    spec.gravity = Vec3::new(0.0, -9.81, 0.0);
    spec.rayleigh_alpha = 19.0;
    spec.settings.step_size = 0.01;
    spec.settings.contact_iterations = contact_iterations;
    // The contact bounds alone decide (the local error bound halves the first, impact step too).
    spec.settings.max_step_error = f64::INFINITY;
    let mut m = Model::new(spec).unwrap();
    // Falling at 5 cm/s: the first step's solve, linearised with the floor out of reach, moves
    // the block about v·h = 0.5 mm down, through the floor 0.02 mm below.
    // (The floor's nodes, appended after the block's, stay at rest.)
    let x = m.positions().to_vec();
    let v: Vec<Vec3> = (0..x.len())
        .map(|i| {
            if i < block_nodes {
                Vec3::new(0.0, -0.05, 0.0)
            } else {
                Vec3::zeros()
            }
        })
        .collect();
    m.set_positions_velocities(&x, &v).unwrap();
    let mut deepest = 0.0f64;
    let reports = (0..10)
        .map(|_| {
            let r = m.step(0.01).unwrap();
            let x = m.positions();
            for &(u, l) in &pairs {
                deepest = deepest.max(x[l].y - x[u].y);
            }
            r
        })
        .collect();
    (reports, deepest)
}

#[test]
fn a_contact_iteration_takes_the_step_that_runs_through_a_contact() {
    let defaults = SolverSettings::default();
    let (plain, plain_depth) = block_landing(0);
    let (iterated, iterated_depth) = block_landing(1);
    let halvings = |r: &[StepReport]| r.iter().map(|s| s.rejected).sum::<usize>();
    let solves = |r: &[StepReport]| r.iter().map(|s| s.newton_iterations).sum::<usize>();
    eprintln!(
        "plain: {} halvings, {} solves, {:.4} mm deep; one iteration: {} halvings, {} solves, \
         {:.4} mm deep",
        halvings(&plain),
        solves(&plain),
        plain_depth * 1e3,
        halvings(&iterated),
        solves(&iterated),
        iterated_depth * 1e3
    );
    // Measured: plain 10 halvings, 30 solves, 0.067 mm deep; one iteration no halving, 11
    // solves (the landing step's two and one per step after), 0.002 mm deep.
    // Plain rejection halves the landing step (the scenario provokes the bound) ...
    assert!(
        halvings(&plain) > 0,
        "the landing no longer runs through the floor"
    );
    // ... the iteration takes it whole, in fewer solves, and lands no deeper than the bound on
    // one step's deepening allows (from 0 at the start).
    assert_eq!(halvings(&iterated), 0);
    assert!(solves(&iterated) < solves(&plain));
    for depth in [plain_depth, iterated_depth] {
        assert!(depth <= defaults.max_penetration_increase, "{depth}");
    }
}
