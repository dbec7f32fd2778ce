//! Factorisation reuse (issue 7 §3, `solver.reuseIterations`): a solve runs conjugate gradients
//! preconditioned with the last factorisation and factorises only when they do not converge.
//! The run must be the direct solves' run to well under the metrics' precision, must factorise
//! less, and a run continued from a saved state must repeat the original bit for bit.
//!
//! At the reference toolkit's 5 ms steps: at 25 ms steps consecutive tangents differ
//! too much for the preconditioned iterations to converge and no solve reuses a factorisation
//! (U3L2 at level 0: 0 of 20 solves, measured in session 7), so reuse stays off by default.

use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::runner::{apply_inputs, run_case};
use lipjaw::scene::{Case, case};
use lipjaw::simulation::Simulation;

fn u3l2() -> Case {
    case(2, "U3L2").unwrap()
}

/// Internal and communication step (s).
const STEP: f64 = 0.005;

fn coarse(reuse_iterations: usize) -> SimulationConfig {
    let mut c = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    c.solver.step_size = STEP;
    c.solver.reuse_iterations = reuse_iterations;
    c
}

/// The case's scene on the coarse level at 5 ms steps, with `reuse_iterations`.
fn simulation(case: &Case, reuse_iterations: usize) -> Simulation {
    Simulation::new(SimulationConfig {
        scene: case.scene,
        ..coarse(reuse_iterations)
    })
    .unwrap()
}

#[test]
fn reuse_changes_the_run_by_far_less_than_its_precision_and_factorises_less() {
    let case = u3l2();
    let direct = run_case(&coarse(0), &case, STEP).unwrap();
    let reused = run_case(&coarse(10), &case, STEP).unwrap();
    let (d, r) = (&direct.metrics, &reused.metrics);
    let diffs = [
        (d.upper_protrusion_mm - r.upper_protrusion_mm).abs(),
        (d.lower_protrusion_mm - r.lower_protrusion_mm).abs(),
        (d.opening_width_mm - r.opening_width_mm).abs(),
        (d.opening_height_mm - r.opening_height_mm).abs(),
        (d.opening_area_mm2 - r.opening_area_mm2).abs(),
    ];
    eprintln!(
        "factorisations {} → {}, reused solves {} ({} iterations); |Δ| Pu Pl W H A = {diffs:?}",
        direct.counters.factorizations,
        reused.counters.factorizations,
        reused.counters.reused_solves,
        reused.counters.reuse_iterations,
    );
    // Metrics to 1e-3 mm / mm² (the accuracy study's differences are 0.04–0.3 mm).
    assert!(diffs.iter().all(|&x| x < 1e-3), "{diffs:?}");
    assert_eq!(direct.counters.reused_solves, 0);
    assert!(reused.counters.reused_solves > 0);
    // 51 of 102 when written (tolerance 1e-8, at most 10 iterations).
    assert!(
        3 * reused.counters.factorizations <= 2 * direct.counters.factorizations,
        "reuse saved less than a third of the factorisations: {} of {}",
        reused.counters.factorizations,
        direct.counters.factorizations
    );
}

/// Drives `n` communication steps from time `t0` with the case's inputs; returns the metrics'
/// bits after each.
fn drive(sim: &mut Simulation, case: &Case, t0: f64, n: usize) -> Vec<[u64; 5]> {
    (0..n)
        .map(|k| {
            let t = t0 + k as f64 * STEP;
            apply_inputs(sim, case, t);
            sim.advance(STEP).unwrap();
            let m = sim.metrics();
            [
                m.upper_protrusion_mm.to_bits(),
                m.lower_protrusion_mm.to_bits(),
                m.opening_width_mm.to_bits(),
                m.opening_height_mm.to_bits(),
                m.opening_area_mm2.to_bits(),
            ]
        })
        .collect()
}

#[test]
fn a_run_continued_from_a_saved_state_repeats_bit_for_bit_with_reuse() {
    let case = u3l2();
    let mut sim = simulation(&case, 10);
    drive(&mut sim, &case, 0.0, 10);
    // The state keeps the factorisation the next solve reuses.
    let saved = sim.save_state();
    assert!(
        saved.factor.is_some(),
        "no factorisation to keep: the test shows nothing"
    );
    let t1 = sim.time();
    let reused_before = sim.counters().reused_solves;
    let first = drive(&mut sim, &case, t1, 10);
    assert!(
        sim.counters().reused_solves > reused_before + 1,
        "the continuation reused no factorisation, so the test shows nothing"
    );
    let reused_first = sim.counters().reused_solves - reused_before;
    sim.restore_state(&saved).unwrap();
    let before = sim.counters().reused_solves;
    let second = drive(&mut sim, &case, t1, 10);
    assert_eq!(first, second);
    // The restored run reused the same factorisations, its first solve included.
    assert_eq!(sim.counters().reused_solves - before, reused_first);
    // Through bytes, into a freshly built simulation: the same again.
    let bytes = saved.to_bytes();
    let parsed = lipjaw::simulation::SimState::from_bytes(&bytes).unwrap();
    assert_eq!(parsed.factor, saved.factor);
    let mut other = simulation(&case, 10);
    other.restore_state(&parsed).unwrap();
    assert_eq!(drive(&mut other, &case, t1, 10), first);
}

#[test]
fn saving_and_restoring_the_state_at_every_step_leaves_a_run_with_reuse_unchanged() {
    // A master that saves the state at every communication point and rolls back to it must
    // get the run of one that never saves: the restore reuses the saved factorisation (until
    // session 22 saving and restoring made the next solve factorise, so such a master got
    // another run and no reuse).
    let case = u3l2();
    let mut plain = simulation(&case, 10);
    let mut saving = simulation(&case, 10);
    let a = drive(&mut plain, &case, 0.0, 20);
    let b: Vec<[u64; 5]> = (0..20)
        .flat_map(|k| {
            let saved = saving.save_state();
            saving.restore_state(&saved).unwrap();
            drive(&mut saving, &case, k as f64 * STEP, 1)
        })
        .collect();
    assert_eq!(a, b);
    assert!(plain.counters().reused_solves > 0);
    assert_eq!(
        plain.counters().reused_solves,
        saving.counters().reused_solves
    );
    // Without reuse the state keeps no factorisation (it would only cost memory).
    let direct = simulation(&case, 0);
    assert!(direct.save_state().factor.is_none());
}

#[test]
fn a_state_with_a_factorisation_of_another_pattern_is_refused() {
    let case = u3l2();
    let mut sim = simulation(&case, 10);
    drive(&mut sim, &case, 0.0, 4);
    let mut st = sim.save_state();
    let before = sim.save_state();
    let mut f = (**st.factor.as_ref().expect("a factorisation to keep")).clone();
    f.l_values.pop();
    st.factor = Some(std::sync::Arc::new(f));
    let e = sim.restore_state(&st).unwrap_err();
    assert!(e.contains("factorisation"), "{e}");
    // Nothing changed.
    assert_eq!(sim.save_state().values, before.values);
    // Truncated or corrupted bytes are refused by the parser.
    let bytes = before.to_bytes();
    assert!(lipjaw::simulation::SimState::from_bytes(&bytes[..bytes.len() - 8]).is_err());
    let mut flipped = bytes.clone();
    let last = flipped.len() - 3;
    flipped[last] ^= 0x10;
    let e = lipjaw::simulation::SimState::from_bytes(&flipped).unwrap_err();
    assert!(e.contains("checksum"), "{e}");
    assert!(lipjaw::simulation::SimState::from_bytes(&bytes).is_ok());
}
