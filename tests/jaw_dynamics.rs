//! The jaw alone (no face), integrated by the standalone backward-Euler integrator.
//! Run with `cargo test --test jaw_dynamics -- --nocapture` to see the measured numbers.

use lipjaw::anatomy::AnatomyParams;
use lipjaw::jaw::{BackwardEuler, DOF_S, DOF_THETA, JawParams, Mandible, RigidState};
use lipjaw::rigid::RigidBodyDofs;
use lipjaw::scene::{JawMuscle, Profile};
use std::f64::consts::PI;

const OPENERS: [JawMuscle; 2] = [
    JawMuscle::AnteriorDigastric,
    JawMuscle::InferiorLateralPterygoid,
];
const CLOSERS: [JawMuscle; 6] = [
    JawMuscle::AnteriorTemporalis,
    JawMuscle::MiddleTemporalis,
    JawMuscle::PosteriorTemporalis,
    JawMuscle::SuperficialMasseter,
    JawMuscle::DeepMasseter,
    JawMuscle::MedialPterygoid,
];

fn forces(b: &Mandible, q: &[f64], v: &[f64]) -> ([f64; 2], [f64; 4], [f64; 4]) {
    let (mut f, mut kq, mut kv) = ([0.0; 2], [0.0; 4], [0.0; 4]);
    b.applied_forces(q, v, 0.0, &mut f, &mut kq, &mut kv);
    (f, kq, kv)
}

/// Upward zero crossings of x(t) − x̄ (linear interpolation); returns the mean period.
fn mean_period(t: &[f64], x: &[f64], mean: f64) -> (f64, usize) {
    let mut cross = Vec::new();
    for i in 1..x.len() {
        let (a, b) = (x[i - 1] - mean, x[i] - mean);
        if a < 0.0 && b >= 0.0 {
            cross.push(t[i - 1] + (t[i] - t[i - 1]) * (-a) / (b - a));
        }
    }
    let n = cross.len() - 1;
    ((cross[n] - cross[0]) / n as f64, n)
}

fn free_swing_params() -> JawParams {
    JawParams {
        bite_stop: false,
        incisal_stop: false,
        max_rotation_rad: None,
        muscles: false,
        ..Default::default()
    }
}

/// (a) With s pinned in the fossa, the jaw is a damped compound pendulum about the TMJ.
/// Prediction: linearise at the equilibrium θ* (Q_θ = 0): M = M_θθ(θ*), K = −∂Q_θ/∂θ,
/// C = −∂Q_θ/∂θ̇, ω_d = √(K/M − (C/2M)²). Cross-check against the closed form for the
/// undamped pendulum, T₀ = 2π √((I + m d²)/(m g d)) with d the condyle–COM distance.
#[test]
fn pinned_swing_period_matches_small_oscillation_analysis() {
    let b = Mandible::new(&AnatomyParams::default(), free_swing_params());
    let p = *b.params();
    // Equilibrium by Newton on Q_θ.
    let mut q = [0.0, 1.0];
    for _ in 0..50 {
        let (f, kq, _) = forces(&b, &q, &[0.0, 0.0]);
        q[1] -= f[1] / kq[3];
    }
    let (f, kq, kv) = forces(&b, &q, &[0.0, 0.0]);
    assert!(f[1].abs() < 1e-12);
    let mut m = [0.0; 4];
    b.mass_matrix(&q, &mut m);
    let (mm, k, c) = (m[3], -kq[3], -kv[3]);
    let wd = (k / mm - (c / (2.0 * mm)).powi(2)).sqrt();
    let t_pred = 2.0 * PI / wd;
    let d = (b.com(&[0.0, 0.0]) - b.condyle_rest()).norm();
    let t0 =
        2.0 * PI * ((p.inertia_kgm2 + p.mass_kg * d * d) / (p.mass_kg * p.gravity_m_s2 * d)).sqrt();
    assert!((k / mm - (2.0 * PI / t0).powi(2)).abs() < 1e-9 * k / mm);

    let mut integ = BackwardEuler::new(2e-4);
    integ.fixed = vec![true, false];
    let mut st = RigidState {
        t: 0.0,
        q: vec![0.0, q[1] + 0.02],
        qdot: vec![0.0, 0.0],
    };
    let (mut ts, mut th) = (vec![0.0], vec![st.q[1]]);
    let mut max_path_err = 0.0f64;
    while st.t < 2.0 {
        integ.advance(&b, &mut st, 2e-4).unwrap();
        ts.push(st.t);
        th.push(st.q[1]);
        max_path_err = max_path_err.max(path_error(&b, &st.q));
    }
    let (t_sim, n) = mean_period(&ts, &th, q[1]);
    let err = (t_sim - t_pred).abs() / t_pred;
    println!(
        "pinned swing: θ* = {:.4} rad, M = {:.4e} kg m², K = {:.4e} N m/rad, C = {:.3e} N m s, \
         T_pred = {:.5} s (undamped closed form {:.5} s), T_sim = {:.5} s over {n} periods, error {:.3} %",
        q[1],
        mm,
        k,
        c,
        t_pred,
        t0,
        t_sim,
        100.0 * err
    );
    assert!(n >= 3);
    assert!(err < 0.02, "period error {err}");
    assert!(max_path_err < 1e-6);
}

/// (a, 2-DOF) With the path limits off too, the condyle slides: the equilibrium is where the
/// (continued) cubic path is lowest, y′(s*) = 0, with the COM below the condyle. Gravity's
/// stiffness there is K = m g diag(y″(s*), d) (the potential m g y_c separates), M(q*) couples s
/// and θ. Released along one eigenvector of K v = ω² M v (no damping), the jaw must swing with
/// that mode's period.
#[test]
fn sliding_swing_periods_match_the_coupled_modes() {
    let b = Mandible::new(
        &AnatomyParams::default(),
        JawParams {
            path_limits: false,
            frame_damping_per_s: 0.0,
            rotary_damping_per_s: 0.0,
            ..free_swing_params()
        },
    );
    let mut q = [0.015, 1.0];
    for _ in 0..50 {
        let (f, kq, _) = forces(&b, &q, &[0.0, 0.0]);
        let det = kq[0] * kq[3] - kq[1] * kq[2];
        let dx = [
            -(kq[3] * f[0] - kq[1] * f[1]) / det,
            -(-kq[2] * f[0] + kq[0] * f[1]) / det,
        ];
        q[0] += dx[0];
        q[1] += dx[1];
    }
    let (f, kq, _) = forces(&b, &q, &[0.0, 0.0]);
    assert!(f[0].abs() < 1e-10 && f[1].abs() < 1e-10);
    assert!(b.params().path.dy(q[0]).abs() < 1e-9);
    let k = nalgebra::Matrix2::new(-kq[0], -kq[1], -kq[2], -kq[3]);
    let mut mv = [0.0; 4];
    b.mass_matrix(&q, &mut mv);
    let m = nalgebra::Matrix2::new(mv[0], mv[1], mv[2], mv[3]);
    // Symmetric reduction: L⁻¹ K L⁻ᵀ with M = L Lᵀ.
    let l = m.cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let eig = (li * k * li.transpose()).symmetric_eigen();
    for mode in 0..2 {
        let w = eig.eigenvalues[mode].sqrt();
        let t_pred = 2.0 * PI / w;
        let v = li.transpose() * eig.eigenvectors.column(mode);
        let amp = 0.01 / v.amax();
        let mut st = RigidState {
            t: 0.0,
            q: vec![q[0] + amp * v[0], q[1] + amp * v[1]],
            qdot: vec![0.0, 0.0],
        };
        let h = t_pred / 2000.0;
        let mut integ = BackwardEuler::new(h);
        let (mut ts, mut xs) = (vec![0.0], vec![st.q[1]]);
        let (mut ss, mut max_path_err) = (vec![st.q[0]], 0.0f64);
        while st.t < 5.0 * t_pred {
            integ.advance(&b, &mut st, h).unwrap();
            ts.push(st.t);
            xs.push(st.q[1]);
            ss.push(st.q[0]);
            max_path_err = max_path_err.max(path_error(&b, &st.q));
        }
        // Measure on the coordinate with the larger modal amplitude.
        let (x, mean) = if v[1].abs() * 0.05 > v[0].abs() {
            (&xs, q[1])
        } else {
            (&ss, q[0])
        };
        let (t_sim, n) = mean_period(&ts, x, mean);
        let err = (t_sim - t_pred).abs() / t_pred;
        println!(
            "sliding swing mode {mode}: s* = {:.2} mm, θ* = {:.4} rad, shape (s, θ) = ({:.3e}, {:.3e}), \
             T_pred = {:.5} s, T_sim = {:.5} s over {n} periods, error {:.3} %",
            q[0] * 1e3,
            q[1],
            v[0],
            v[1],
            t_pred,
            t_sim,
            100.0 * err
        );
        assert!(err < 0.02, "mode {mode} period error {err}");
        assert!(max_path_err < 1e-6);
    }
}

/// Distance of the condyle from the path curve, |y_C − y₀ − y(z_C − z₀)| (m).
fn path_error(b: &Mandible, q: &[f64]) -> f64 {
    let c = b.condyle(q) - b.condyle_rest();
    (c.y - b.params().path.y(c.z)).abs()
}

struct Run {
    opening_mm: Vec<f64>,
    max_penetration: f64,
    max_incisal: f64,
    s_range: (f64, f64),
    max_path_err: f64,
    finite: bool,
    final_state: RigidState,
}

/// Runs the jaw alone from `start` with per-muscle activation profiles.
fn run(b: &mut Mandible, start: RigidState, acts: &[(JawMuscle, Profile)], t_end: f64) -> Run {
    let h = 1e-3;
    let mut integ = BackwardEuler::new(h);
    let mut st = start;
    let mut out = Run {
        opening_mm: vec![],
        max_penetration: 0.0,
        max_incisal: f64::NEG_INFINITY,
        s_range: (f64::INFINITY, f64::NEG_INFINITY),
        max_path_err: 0.0,
        finite: true,
        final_state: st.clone(),
    };
    while st.t < t_end - 1e-12 {
        for (m, p) in acts {
            b.set_activation(*m, p.at(st.t + h));
        }
        integ.advance(b, &mut st, h).unwrap();
        out.finite &= st.q.iter().chain(&st.qdot).all(|x| x.is_finite());
        out.opening_mm.push(b.opening_mm(&st.q));
        out.max_penetration = out.max_penetration.max(b.bite_penetration(&st.q));
        out.max_incisal = out.max_incisal.max(b.incisal_penetration(&st.q));
        out.s_range.0 = out.s_range.0.min(st.q[DOF_S]);
        out.s_range.1 = out.s_range.1.max(st.q[DOF_S]);
        out.max_path_err = out.max_path_err.max(path_error(b, &st.q));
    }
    out.final_state = st;
    out
}

fn default_jaw() -> Mandible {
    Mandible::new(&AnatomyParams::default(), JawParams::default())
}

/// (c) Released open with the closers on, the jaw closes onto the occlusal stops and stays there.
#[test]
fn closing_jaw_stops_at_occlusion() {
    let mut b = default_jaw();
    let start = RigidState {
        t: 0.0,
        q: vec![2e-3, 0.2],
        qdot: vec![0.0, 0.0],
    };
    let acts: Vec<_> = CLOSERS
        .iter()
        .map(|&m| (m, Profile::constant(0.3)))
        .collect();
    let r = run(&mut b, start, &acts, 0.5);
    let last = *r.opening_mm.last().unwrap();
    println!(
        "closing onto the stop: start opening {:.2} mm, final opening {:.4} mm, max penetration {:.4} mm, final q = {:?}",
        b.opening_mm(&[2e-3, 0.2]),
        last,
        r.max_penetration * 1e3,
        r.final_state.q
    );
    assert!(r.finite);
    assert!(
        r.max_penetration < 0.1e-3,
        "penetration {}",
        r.max_penetration
    );
    assert!(last.abs() < 0.3, "final opening {last} mm");
    assert!(r.final_state.qdot.iter().all(|v| v.abs() < 1e-3));
    assert!(r.max_path_err < 1e-6);
    assert!(
        r.max_incisal < 0.1e-3,
        "incisal penetration {}",
        r.max_incisal
    );
}

/// (f) Occlusion has two stops: the molars and the incisors. From rest, with the elevators
/// whose lines also pull forward (anterior temporalis, masseters, medial pterygoid) at 0.3 the
/// jaw settles in occlusion on both; with the lateral pterygoids at 0.3 besides and those
/// elevators at 0.1 it protrudes as it closes, and its lower incisors slide down the upper
/// ones' lingual face, over their edge and past their labial face instead of through them, and
/// ends 15.2 mm forward and 3.1 mm up, in front of them with the molars touching. Without the
/// incisal stop the jaw pivots on the molar stop and the lower incisors enter the upper ones by
/// 1.4 mm (elevators alone, settling 1.0 mm forward and 0.3 mm up) and 2.8 mm on the way
/// forward.
#[test]
fn a_protruding_jaw_slides_over_the_upper_incisors_instead_of_through_them() {
    let pterygoids = [
        JawMuscle::InferiorLateralPterygoid,
        JawMuscle::SuperiorLateralPterygoid,
    ];
    let scenario = |incisal_stop: bool, protrusion: f64, closing: f64| {
        let mut b = Mandible::new(
            &AnatomyParams::default(),
            JawParams {
                incisal_stop,
                ..Default::default()
            },
        );
        let start = RigidState::at_rest(&b);
        let acts: Vec<_> = CLOSERS
            .iter()
            .filter(|&&m| m != JawMuscle::MiddleTemporalis && m != JawMuscle::PosteriorTemporalis)
            .map(|&m| (m, Profile::constant(closing)))
            .chain(
                pterygoids
                    .iter()
                    .map(|&m| (m, Profile::constant(protrusion))),
            )
            .collect();
        let r = run(&mut b, start, &acts, 0.5);
        let q = r.final_state.q.clone();
        let travel = b.lower_incisor_point(&q) - b.lower_incisor_rest();
        println!(
            "incisal stop {incisal_stop}, pterygoids {protrusion}, closers {closing}: deepest incisal {:.4} mm, molar {:.4} mm, lower incisor {:.2} mm forward, {:.2} mm up, opening {:.2} mm",
            r.max_incisal * 1e3,
            r.max_penetration * 1e3,
            travel.z * 1e3,
            travel.y * 1e3,
            r.opening_mm.last().unwrap()
        );
        assert!(r.finite && r.max_path_err < 1e-6);
        (r, travel, b.incisal_penetration(&q), b.bite_penetration(&q))
    };
    // Elevators alone: occlusion on both stops.
    let (r, travel, incisal, molar) = scenario(true, 0.0, 0.3);
    assert!(r.max_incisal < 0.05e-3 && r.max_penetration < 0.05e-3);
    assert!(
        incisal > 0.0 && molar > 0.0,
        "on both stops: {incisal}, {molar}"
    );
    assert!(travel.norm() < 0.05e-3, "settled {travel:?} from occlusion");
    let (r, ..) = scenario(false, 0.0, 0.3);
    assert!(
        r.max_incisal > 0.5e-3,
        "without the stop: {}",
        r.max_incisal
    );
    // Protruding while closing: over the upper incisors, not through them.
    let (r, travel, incisal, molar) = scenario(true, 0.3, 0.1);
    assert!(r.max_incisal < 0.05e-3, "incisal {}", r.max_incisal);
    // Clear of the upper incisors, in front of them (the overjet 5 mm plus the 2 mm lower edge)
    // and above its rest height, on the molars.
    assert!(
        incisal < 0.0 && travel.z > 7e-3 && travel.y > 0.0,
        "ends {travel:?}, {incisal}"
    );
    assert!(molar > 0.0, "on the molars: {molar}");
    let (r, ..) = scenario(false, 0.3, 0.1);
    assert!(r.max_incisal > 1e-3, "without the stop: {}", r.max_incisal);
}

/// (b, d) Openers at several levels, ramped like the paper (0 → a over 400 ms), held to 1 s.
#[test]
fn openers_open_the_jaw_monotonically() {
    println!("jaw alone, openers (anterior digastric + inferior lateral pterygoid) at a:");
    println!("  a     opening@0.5s  opening@1.0s  s@1.0s(mm)  θ@1.0s(rad)");
    let mut prev = f64::NEG_INFINITY;
    for a in [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0] {
        let mut b = default_jaw();
        let start = RigidState::at_rest(&b);
        let acts: Vec<_> = OPENERS
            .iter()
            .map(|&m| (m, Profile(vec![(0.0, 0.0), (0.4, a), (1.0, a)])))
            .collect();
        let r = run(&mut b, start, &acts, 1.0);
        let (o5, o10) = (r.opening_mm[499], *r.opening_mm.last().unwrap());
        println!(
            "  {a:.2}  {o5:11.2}  {o10:12.2}  {:10.2}  {:11.4}",
            r.final_state.q[DOF_S] * 1e3,
            r.final_state.q[DOF_THETA]
        );
        assert!(r.finite);
        assert!(r.max_path_err < 1e-6);
        let l = b.params().path.length;
        assert!(
            r.s_range.0 > -0.1e-3 && r.s_range.1 < l + 0.1e-3,
            "{:?}",
            r.s_range
        );
        assert!(o10 > prev, "opening must grow with activation");
        assert!(o10 <= 50.0, "opening {o10} mm beyond anatomical limits");
        prev = o10;
    }
}

/// (e) Everything at full activation, and the openers at full activation: completes, stays within
/// anatomical limits, nothing non-finite.
#[test]
fn full_activation_stays_anatomical() {
    let mut b = default_jaw();
    let start = RigidState::at_rest(&b);
    let acts: Vec<_> = JawMuscle::ALL
        .iter()
        .map(|&m| (m, Profile(vec![(0.0, 0.0), (0.1, 1.0)])))
        .collect();
    let r = run(&mut b, start, &acts, 0.5);
    let o = r
        .opening_mm
        .iter()
        .fold(f64::NEG_INFINITY, |m, &x| m.max(x));
    println!(
        "all muscles at 1.0: max opening {o:.2} mm, final {:.2} mm, max penetration {:.3} mm, s range {:.2}..{:.2} mm",
        r.opening_mm.last().unwrap(),
        r.max_penetration * 1e3,
        r.s_range.0 * 1e3,
        r.s_range.1 * 1e3
    );
    assert!(r.finite && o <= 50.0 && r.max_penetration < 0.5e-3);

    let mut b = default_jaw();
    let start = RigidState::at_rest(&b);
    let acts: Vec<_> = OPENERS
        .iter()
        .map(|&m| (m, Profile(vec![(0.0, 0.0), (0.1, 1.0)])))
        .collect();
    let r = run(&mut b, start, &acts, 0.5);
    let o = r
        .opening_mm
        .iter()
        .fold(f64::NEG_INFINITY, |m, &x| m.max(x));
    println!(
        "openers at 1.0 (step): max opening {o:.2} mm, final {:.2} mm, s range {:.2}..{:.2} mm",
        r.opening_mm.last().unwrap(),
        r.s_range.0 * 1e3,
        r.s_range.1 * 1e3
    );
    assert!(r.finite && o <= 50.0 && o > 5.0);
}

/// The TMJ capsule/ligament stop (θ_max) engages at a normal adult maximal opening: with the
/// condyle at the crest of the eminence the incisors are 35–50 mm apart there.
#[test]
fn the_rotation_stop_sits_at_a_normal_maximal_opening() {
    let p = JawParams::default();
    let jaw = Mandible::new(&AnatomyParams::default(), p);
    let tmax = p.max_rotation_rad.unwrap();
    let open = jaw.opening_mm(&[p.path.length, tmax]);
    eprintln!("opening at θ_max = {tmax} rad with the condyle at the crest: {open:.1} mm");
    assert!((35.0..=50.0).contains(&open), "{open} mm");
}

/// The jaw opening is the lower mid-incisor point's travel from occlusion: zero at rest, growing
/// from the first millimetre as the jaw lowers (the condyle sliding forward with the pitch), and
/// never below the vertical mouth opening (the lower incisor's descent). The old measure, the
/// change of the upper-to-lower incisor distance, went negative first (the lower tip sits above
/// and behind the upper one) and read 10 mm only at 18.8 mm of descent.
#[test]
fn the_jaw_opening_is_the_lower_incisors_travel_and_grows_from_occlusion() {
    let jaw = default_jaw();
    let l0 = jaw.lower_incisor_rest();
    assert!(jaw.opening_mm(&[0.0, 0.0]).abs() < 1e-12);
    let mut prev = 0.0;
    for k in 1..=30 {
        let theta = 0.01 * k as f64;
        // Forward travel proportional to the pitch, as the openers move the jaw (experiment 3
        // ends near s = 7.9 mm at θ = 0.17 rad).
        let q = [0.046 * theta, theta];
        let open = jaw.opening_mm(&q);
        let descent = (l0.y - jaw.lower_incisor_point(&q).y) * 1e3;
        assert!(open > prev, "θ {theta}: {open} mm after {prev} mm");
        assert!(descent > 0.0, "θ {theta}: the incisor rose by {}", -descent);
        // The documented equivalence: up to the study's openings the travel is the vertical
        // mouth opening (the descent) within 0.1 mm at 10 mm, a little more beyond.
        if open <= 12.0 {
            assert!(
                open - descent < 0.01 * open + 0.05,
                "θ {theta}: {open} vs {descent}"
            );
        }
        prev = open;
    }
}

/// The jaw with `p`, released at rest with the condyle `s0` (m) down the path and rotated 0.2
/// rad open, the closers stepped to 1.0 for `t_end` s: the jaw, its start opening (mm), the run.
fn clench(p: JawParams, s0: f64, t_end: f64) -> (Mandible, f64, Run) {
    let mut b = Mandible::new(&AnatomyParams::default(), p);
    let start = RigidState {
        t: 0.0,
        q: vec![s0, 0.2],
        qdot: vec![0.0, 0.0],
    };
    let open = b.opening_mm(&start.q);
    let acts: Vec<_> = CLOSERS
        .iter()
        .map(|&m| (m, Profile::constant(1.0)))
        .collect();
    let r = run(&mut b, start, &acts, t_end);
    (b, open, r)
}

/// (h) The force–velocity factor limits how fast the closers shut the jaw. Released 19.9 mm
/// open with the closers stepped to full activation, the jaw alone closes onto its molars; the
/// lower incisor's peak speed and the molars' deepest penetration at the impact, with the
/// factor and without it (the reference's Peck muscles). Measured: 1.24 against 10.8 m/s, the
/// molars 0.046 against 0.080 mm deep; both settle in occlusion. A closer shortening at v_max
/// has no active force left, and its line's speed is a third to a half of the incisor's.
#[test]
fn force_velocity_limits_the_closing_speed() {
    let slam = |force_velocity: bool| {
        let mut p = JawParams::default();
        p.hill.force_velocity = force_velocity;
        let (_, open, r) = clench(p, 2e-3, 0.3);
        let peak = r
            .opening_mm
            .windows(2)
            .map(|w| (w[0] - w[1]) / 1e-3 * 1e-3)
            .fold(0.0, f64::max);
        let last = *r.opening_mm.last().unwrap();
        println!(
            "closers 0 -> 1 from {open:.1} mm open, force-velocity {force_velocity}: peak closing \
             speed {peak:.3} m/s, molars at most {:.4} mm deep, final opening {last:.3} mm",
            r.max_penetration * 1e3
        );
        assert!(r.finite);
        (peak, r.max_penetration, last)
    };
    let (v_peck, pen_peck, last_peck) = slam(false);
    let (v_hill, pen_hill, last_hill) = slam(true);
    assert!(v_hill < 0.5 * v_peck, "{v_hill} vs {v_peck} m/s");
    assert!(pen_hill < pen_peck, "{pen_hill} vs {pen_peck} m");
    for last in [last_peck, last_hill] {
        assert!(last.abs() < 0.3, "final opening {last} mm");
    }
}

/// (h) Closing from wide open with the condyle far down the eminence, the closers at 1.0 shut
/// the jaw before the condyle is back, and the lower incisors meet the upper ones from in front:
/// the jaw locks there, pressed onto the upper incisors' labial face (measured in session 23:
/// condyle 4.98 mm down the path, lower incisors 6.92 mm forward and 1.86 mm up, the posture the
/// stability report's closer step reaches through the FMU). From a condyle 2 mm down it returns
/// to occlusion, and so does every such clench without the incisal stop: the closers pull the
/// condyle back up the eminence, so the lock is between the stops, not a forward pull.
#[test]
fn closing_from_a_protruded_open_jaw_locks_on_the_incisal_stop() {
    let close_from = |s0: f64, incisal_stop: bool| {
        let p = JawParams {
            incisal_stop,
            ..JawParams::default()
        };
        let (b, open, r) = clench(p, s0, 0.5);
        assert!(r.finite);
        let q = &r.final_state.q;
        let d = (b.lower_incisor_point(q) - b.lower_incisor_rest()) * 1e3;
        println!(
            "closers at 1.0 from s = {:.0} mm, {:.1} mm open, incisal stop {incisal_stop}: \
             condyle {:.2} mm down the path, lower incisors {:.2} mm forward, {:.2} mm up",
            s0 * 1e3,
            open,
            q[DOF_S] * 1e3,
            d.z,
            d.y
        );
        (q[DOF_S] * 1e3, d.z)
    };
    let (s, fwd) = close_from(2e-3, true);
    assert!(s.abs() < 0.2 && fwd.abs() < 0.2, "{s} mm, {fwd} mm");
    let (s, fwd) = close_from(12e-3, true);
    assert!(s > 3.0 && fwd > 5.0, "no lock: {s} mm, {fwd} mm");
    let (s, fwd) = close_from(12e-3, false);
    assert!(s.abs() < 0.2 && fwd.abs() < 0.2, "{s} mm, {fwd} mm");
}
