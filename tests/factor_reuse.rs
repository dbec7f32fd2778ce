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
    let cfg = SimulationConfig {
        scene: case.scene,
        ..coarse(10)
    };
    let mut sim = Simulation::new(cfg).unwrap();
    drive(&mut sim, &case, 0.0, 10);
    // As fmi2GetFMUstate does: forget the factorisation, then save.
    sim.forget_factorization();
    let saved = sim.save_state();
    let t1 = sim.time();
    let reused_before = sim.counters().reused_solves;
    let first = drive(&mut sim, &case, t1, 10);
    assert!(
        sim.counters().reused_solves > reused_before,
        "the continuation reused no factorisation, so the test shows nothing"
    );
    sim.restore_state(&saved).unwrap();
    let second = drive(&mut sim, &case, t1, 10);
    assert_eq!(first, second);
}
