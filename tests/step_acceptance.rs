//! The contact acceptance check of the linearly implicit step (issue 3's contact bound): with
//! large steps an attempt that ends deeper than `solver.max_penetration` is rejected and halved,
//! so no accepted state has more; the default bound leaves normal runs untouched.

use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::runner::{CaseResult, run_case};
use lipjaw::scene::experiment;

/// U3L2 (experiment 2's protocol) at the coarse level with 25 ms steps and communication steps.
fn u3l2_at_25_ms(max_penetration: f64) -> CaseResult {
    let case = experiment(2)
        .unwrap()
        .into_iter()
        .find(|c| c.name == "U3L2")
        .unwrap();
    let mut base = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    base.solver.step_size = 0.025;
    base.solver.max_penetration = max_penetration;
    run_case(&base, &case, 0.025).unwrap()
}

#[test]
fn large_steps_that_penetrate_too_deep_are_halved() {
    let free = u3l2_at_25_ms(f64::INFINITY);
    let bound = 3e-4;
    let checked = u3l2_at_25_ms(bound);
    eprintln!(
        "25 ms steps: max penetration {:.3} mm unchecked ({} sub-steps), {:.3} mm with a {:.1} mm \
         bound ({} sub-steps)",
        free.max_penetration_mm,
        free.substeps,
        checked.max_penetration_mm,
        bound * 1e3,
        checked.substeps
    );
    assert!(
        free.max_penetration_mm > 1e3 * bound,
        "the scenario no longer provokes the bound"
    );
    assert_eq!(free.substeps, 0);
    assert!(checked.max_penetration_mm <= 1e3 * bound);
    assert!(checked.substeps > 0);
}

#[test]
fn the_default_bound_is_finite_and_leaves_a_normal_run_unchanged() {
    let d = SimulationConfig::default().solver.max_penetration;
    assert!(d.is_finite() && d > 0.0);
    let case = &experiment(2).unwrap()[0];
    let base = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    let mut off = base.clone();
    off.solver.max_penetration = f64::INFINITY;
    let (a, b) = (
        run_case(&base, case, 0.005).unwrap(),
        run_case(&off, case, 0.005).unwrap(),
    );
    assert_eq!(a.substeps, 0);
    assert_eq!(a.metrics, b.metrics);
}

#[test]
fn a_non_positive_bound_is_refused_by_name() {
    let mut cfg = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    cfg.solver.max_penetration = 0.0;
    let e = lipjaw::simulation::Simulation::new(cfg).err().unwrap();
    assert_eq!(e.parameter, "solver.maxPenetration");
}
