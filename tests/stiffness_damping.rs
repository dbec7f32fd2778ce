//! Step inputs of the OO activation and the stiffness of the Rayleigh β term
//! (`MaterialParams::damping_positive_part`).
//!
//! With the full tangent (the default, MODEL.md's and the reference's) the β K damping is
//! negative in the modes where a stress makes the tangent indefinite: the transverse
//! compression of the OO's isochoric active stress (`tests/engine_element.rs`) and the pressure
//! of squeezed tissue. A slow ramp never excites
//! them; an activation switched from 0 to 1 does, and no halving of the step gets below the
//! instability: the step is refused. With each element tangent's positive part the same inputs
//! complete.

use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::runner::{CaseResult, run_case};
use lipjaw::scene::{OoSet, Profile, case};

/// U3L2 (or every OO set, `all`) at the coarse level (half model, default anatomy and solver)
/// switched from 0 to 1 within one 5 ms communication step at t = 10 ms, run for `duration`:
/// the stability report's `step0to1` and `allOO=1`.
fn step_input(all: bool, duration: f64, positive_part: bool) -> Result<CaseResult, String> {
    let mut case = case(2, "U3L2").unwrap();
    if all {
        case.oo_sets = OoSet::all();
    }
    case.oo_profile = Profile(vec![(0.0, 0.0), (0.01, 0.0), (0.0101, 1.0)]);
    case.duration = duration;
    let mut cfg = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    cfg.materials.damping_positive_part = positive_part;
    run_case(&cfg, &case, 0.005).map_err(|e| e.to_string())
}

/// The lips stayed within a quarter millimetre of their contacts, no element changed its volume
/// by more than `max_volume_change`, and the lips moved forward.
fn check_plausible(r: &CaseResult, max_volume_change: f64) {
    assert!(r.max_penetration_mm < 0.25, "{}", r.max_penetration_mm);
    assert!(
        r.max_volume_change < max_volume_change,
        "{}",
        r.max_volume_change
    );
    let m = r.metrics;
    assert!(
        m.upper_protrusion_mm > 1.0 && m.lower_protrusion_mm > 1.0,
        "{m:?}"
    );
    for v in [m.opening_width_mm, m.opening_height_mm, m.opening_area_mm2] {
        assert!(v.is_finite() && v >= 0.0, "{m:?}");
    }
}

/// The step input is refused with the full tangent's damping and completes, plausibly, with
/// the positive part's.
fn check_step_input(name: &str, all: bool, max_volume_change: f64) {
    let full = step_input(all, 0.1, false);
    let positive = step_input(all, 0.1, true);
    eprintln!(
        "{name} 0 -> 1 step: full tangent {:?}; positive part {:?}",
        full.as_ref().map(|r| r.metrics),
        positive
            .as_ref()
            .map(|r| (r.metrics, r.substeps, r.max_penetration_mm))
    );
    match &full {
        Err(e) => assert!(
            e.starts_with("step failed"),
            "{name}: not a step failure: {e}"
        ),
        Ok(_) => panic!(
            "{name}: the full tangent's damping now carries the step input: the scenario tests nothing"
        ),
    }
    let r = positive.expect("the step input completes with the positive-part damping");
    check_plausible(&r, max_volume_change);
}

#[test]
fn a_step_input_completes_with_the_positive_part_damping() {
    check_step_input("U3L2", false, 0.05);
}

#[test]
fn every_oo_set_stepped_to_full_activation_completes_with_the_positive_part_damping() {
    // 100 kPa of fibre stress in every ring squeezes the tissue against κ = 1 MPa: elements
    // change their volume by up to 6 % (the stability report calls that implausible).
    check_step_input("every OO set", true, 0.1);
}
