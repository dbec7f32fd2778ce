//! The mandible coupled two ways with the face (issue 4): experiment 3's findings, the coupling's
//! sign, extreme activations, and that jaw-at-rest scenes build no jaw.
//!
//! Heavy: run in release mode (`scripts/test` does).

use lipjaw::anatomy::AnatomyParams;
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::findings;
use lipjaw::runner::{COMMUNICATION_STEP, run_case};
use lipjaw::scene::{Case, JawMuscle, Profile, SceneSpec, experiment, upper_lower_all_layers};
use lipjaw::simulation::Simulation;

/// The coarse mesh with the dynamic jaw (experiment 3's scene).
fn coarse_jaw_config() -> SimulationConfig {
    SimulationConfig {
        level: MeshLevel::Coarse,
        scene: SceneSpec {
            dynamic_jaw: true,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn jaw_case(name: &str, oo: f64, muscles: Vec<(JawMuscle, Profile)>) -> Case {
    Case {
        name: name.into(),
        scene: SceneSpec {
            dynamic_jaw: true,
            ..Default::default()
        },
        oo_sets: upper_lower_all_layers(3, 2),
        oo_profile: Profile::paper_ramp(oo),
        jaw_muscles: muscles,
        duration: 0.5,
    }
}

#[test]
fn scenes_with_the_jaw_at_rest_build_no_jaw() {
    let rest = Simulation::new(SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    })
    .unwrap();
    assert!(rest.model().bodies().is_empty());
    let cfg = coarse_jaw_config();
    let jaw = Simulation::new(cfg).unwrap();
    assert_eq!(jaw.model().bodies().len(), 1);
    assert!(jaw.model().dofs() > rest.model().dofs());
}

#[test]
fn oo_activation_closes_the_free_jaw_slightly() {
    let base = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    let passive = run_case(&base, &jaw_case("passive", 0.0, vec![]), COMMUNICATION_STEP).unwrap();
    let active = run_case(&base, &jaw_case("oo", 0.5, vec![]), COMMUNICATION_STEP).unwrap();
    let (o0, o1) = (
        passive.metrics.jaw_opening_mm,
        active.metrics.jaw_opening_mm,
    );
    eprintln!("jaw opening: passive {o0:.3} mm, OO upper 3 + lower 2 at 0.5: {o1:.3} mm");
    assert!(o1 < o0, "OO activation should close the jaw, not open it");
    assert!(o0 - o1 < 5.0, "…slightly");
}

#[test]
fn all_jaw_muscles_at_full_activation_complete_within_anatomical_limits() {
    let base = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    let all: Vec<(JawMuscle, Profile)> = JawMuscle::ALL
        .iter()
        .map(|&m| (m, Profile::paper_ramp(1.0)))
        .collect();
    let r = run_case(&base, &jaw_case("all-at-1", 0.0, all), COMMUNICATION_STEP).unwrap();
    let m = r.metrics;
    eprintln!(
        "all at 1: jaw {:.2} mm, dV {:.4}, substeps {}",
        m.jaw_opening_mm, r.max_volume_change, r.substeps
    );
    for v in [
        m.jaw_opening_mm,
        m.upper_protrusion_mm,
        m.lower_protrusion_mm,
        m.opening_area_mm2,
    ] {
        assert!(v.is_finite());
    }
    assert!((-5.0..=50.0).contains(&m.jaw_opening_mm));
    assert!(
        r.max_volume_change < 0.05,
        "volume change {}",
        r.max_volume_change
    );
}

/// Openers at 1.0 (issue 4) on `anatomy`: every accepted step within anatomical limits (opening
/// at most 50 mm), nothing non-finite; returns (widest opening mm, max |J − 1|, deepest contact
/// mm), or the refusal: the time it came at (s) and the error. (With the lower incisors carried as the whole teeth profile, the phantom
/// upper face on the mandible shoved the lower lip over them and an element inverted.)
fn openers_at_full_activation(anatomy: AnatomyParams) -> Result<(f64, f64, f64), (f64, String)> {
    let cfg = SimulationConfig {
        anatomy,
        ..coarse_jaw_config()
    };
    let mut sim = Simulation::new(cfg).unwrap();
    let ramp = Profile::paper_ramp(1.0);
    let (mut widest, mut worst_dv, mut deepest) = (0.0f64, 0.0f64, 0.0f64);
    // 500 ms in the reference toolkit's 5 ms steps, at which the outcomes below were measured
    // (at 25 ms steps the anatomy before the calibration is refused at 100 ms: the
    // upper teeth contact deepens 0.07 -> 0.18 mm in one step; session 7).
    const STEP: f64 = 0.005;
    for k in 0..100 {
        let a = ramp.at(k as f64 * STEP);
        sim.set_jaw_activation(JawMuscle::AnteriorDigastric, a);
        sim.set_jaw_activation(JawMuscle::InferiorLateralPterygoid, a);
        let st = sim.advance(STEP).map_err(|e| (sim.time(), e.to_string()))?;
        let m = sim.metrics();
        for v in [
            m.jaw_opening_mm,
            m.upper_protrusion_mm,
            m.lower_protrusion_mm,
            m.opening_area_mm2,
            st.max_volume_change,
            st.max_penetration_mm,
        ] {
            assert!(v.is_finite(), "t = {:.3} s: {m:?}", sim.time());
        }
        assert!(
            sim.positions()
                .iter()
                .all(|p| p.iter().all(|c| c.is_finite()))
        );
        assert!(m.jaw_opening_mm <= 50.0, "opening {} mm", m.jaw_opening_mm);
        // The step acceptance bound (a fast opening: 13 mm in the first 95 ms at this level).
        assert!(
            st.max_penetration_mm <= 1e3 * SimulationConfig::default().solver.max_penetration,
            "penetration {}",
            st.max_penetration_mm
        );
        deepest = deepest.max(st.max_penetration_mm);
        widest = widest.max(m.jaw_opening_mm);
        worst_dv = worst_dv.max(st.max_volume_change);
    }
    Ok((widest, worst_dv, deepest))
}

/// On the anatomy before the session-6 calibration the run completes, far open (the calibrated
/// 21 mm needs 0.18), with no element near inversion.
#[test]
fn openers_at_full_activation_complete_within_anatomical_limits() {
    let (widest, worst_dv, deepest) =
        openers_at_full_activation(AnatomyParams::before_calibration())
            .unwrap_or_else(|(t, e)| panic!("openers at 1: refused at t = {t:.3} s: {e}"));
    eprintln!(
        "openers at 1: widest opening {widest:.2} mm, max |J - 1| {worst_dv:.3}, deepest \
         contact {deepest:.3} mm"
    );
    assert!(widest > 21.0, "opening only {widest} mm");
    assert!(worst_dv < 0.1, "max |J - 1| {worst_dv}");
}

/// On the calibrated anatomy of session 6 (the leaning upper lip, the receding upper incisor
/// face) the same fast opening was refused at 95 ms at this level: the upper lip's margin,
/// dragged down by the opening jaw, met the upper teeth 0.94 mm deep within one step however far
/// the step was halved (measured). On the session-8 refit it completes (36.4 mm, max |J − 1|
/// 0.046, deepest contact 0.11 mm). A refusal is an accepted outcome for an extreme case (issue 7: complete,
/// or discard cleanly); this checks that it is one, by name, and that it does not come early.
#[test]
fn openers_at_full_activation_on_the_calibrated_anatomy_complete_or_refuse_cleanly() {
    match openers_at_full_activation(AnatomyParams::default()) {
        Ok((widest, worst_dv, deepest)) => {
            eprintln!(
                "openers at 1 on the calibrated anatomy: widest opening {widest:.2} mm, max \
                 |J - 1| {worst_dv:.3}, deepest contact {deepest:.3} mm"
            );
            assert!(widest > 21.0, "opening only {widest} mm");
            assert!(worst_dv < 0.1, "max |J - 1| {worst_dv}");
        }
        Err((t, e)) => {
            eprintln!("openers at 1 on the calibrated anatomy: refused at t = {t:.3} s: {e}");
            assert!(e.contains("solver.maxPenetration"), "{e}");
            assert!(t >= 0.05, "refused at t = {t} s: {e}");
        }
    }
}

#[test]
fn experiment_3_reproduces_the_findings() {
    let base = SimulationConfig::default();
    assert_eq!(base.solver.step_size, COMMUNICATION_STEP);
    let res: Vec<(String, lipjaw::metrics::LipMetrics)> = experiment(3)
        .unwrap()
        .iter()
        .map(|c| {
            let r = run_case(&base, c, COMMUNICATION_STEP).unwrap();
            eprintln!(
                "{}: jaw {:.2} mm Pu {:.2} Pl {:.2} W {:.2} H {:.2} A {:.1}",
                c.name,
                r.metrics.jaw_opening_mm,
                r.metrics.upper_protrusion_mm,
                r.metrics.lower_protrusion_mm,
                r.metrics.opening_width_mm,
                r.metrics.opening_height_mm,
                r.metrics.opening_area_mm2
            );
            // The contacts hold within 0.1 mm at every accepted step (the communication step is
            // the internal step), during the opening too: the moving lower incisors once had
            // transient spikes here (1.5 mm for two steps near 475 ms in jaw16).
            eprintln!(
                "{}: penetration at 500 ms {:.3} mm, peak {:.3} mm",
                c.name, r.final_penetration_mm, r.max_penetration_mm
            );
            assert!(
                r.max_penetration_mm <= 0.1,
                "{}: peak penetration {} mm",
                c.name,
                r.max_penetration_mm
            );
            // The audit in the deformed mesh (session 16): the lips do not overlap, and the deep
            // faces sliding over the incisal edges stay within the 0.1 mm of the teeth,
            // in all and beyond their rest chords (session 20: at most 0.086 mm in all, 0.076
            // beyond rest, jaw21; until session 19's slave lattice they chorded the edges up to
            // 1.08 mm beyond rest, jaw16, and this test bounded that by 1.5 mm).
            eprintln!("{}: audited {:?}", c.name, r.max_overlap);
            assert!(r.max_overlap.lip_lip_mm <= 0.1, "{:?}", r.max_overlap);
            assert!(
                r.max_overlap.lip_teeth_beyond_rest_mm <= 0.1 && r.max_overlap.lip_teeth_mm <= 0.1,
                "{:?}",
                r.max_overlap
            );
            (c.name.clone(), r.metrics)
        })
        .collect();
    // The calibrated opener levels reach their targets within 1 mm.
    for ((_, m), (target, _)) in res.iter().zip(lipjaw::scene::EXPERIMENT3_OPENER_LEVELS) {
        assert!(
            (m.jaw_opening_mm - target).abs() < 1.0,
            "jaw opening {} vs {target}",
            m.jaw_opening_mm
        );
    }
    for f in findings::experiment3(&res) {
        eprintln!(
            "[{}] {} — {}",
            if f.holds { "holds" } else { "FAILS" },
            f.statement,
            f.detail
        );
        assert!(f.holds, "{}: {}", f.id, f.detail);
    }
}

/// A jaw that protrudes as it closes (the lateral pterygoids 0 → 0.2 and the elevators whose
/// lines also pull forward 0 → 0.05 over 400 ms, held to 500 ms; coarse level): the incisal stop
/// slides the lower incisors down the upper ones' lingual face and over their edge
/// (`tests/jaw_dynamics.rs`), and they end in front of them, under the upper lip, which the
/// lower-teeth contact holds off them. Measured (session 21): the lower incisors 15.2 mm forward
/// and 3.1 mm up; the audit's deepest lip point into the teeth beyond rest 0.061 mm (as the jaw
/// snaps forward past the edge at 0.3 m/s; 0.34 mm in all, level 0's rest chords), 14 halvings.
/// With only the lower lip's points on the lower incisors (before session 21) the incisors
/// passed through the upper lip: the audit read 1.0 mm beyond rest, the deepest the plate's gap
/// can read (its half thickness). (The faster scenario first tried, 0.3 / 0.1 over 200 ms,
/// snaps forward 5 mm in 10 ms and into the upper lip, and since the occlusal stops are in the
/// step acceptance it is refused there, the lips 0.5 mm into the lower incisors.) The stop's
/// own depth is checked on the jaw alone (`tests/jaw_dynamics.rs`) and through the FMU
/// (`tests/python/test_jaw.py`): this run ends the same without it.
#[test]
fn a_protruding_jaw_carries_its_incisors_past_the_upper_ones_and_under_the_upper_lip() {
    let base = SimulationConfig {
        level: MeshLevel::Coarse,
        ..Default::default()
    };
    let ramp = |a: f64| Profile(vec![(0.0, 0.0), (0.4, a), (0.5, a)]);
    let mut muscles: Vec<(JawMuscle, Profile)> = [
        JawMuscle::InferiorLateralPterygoid,
        JawMuscle::SuperiorLateralPterygoid,
    ]
    .iter()
    .map(|&m| (m, ramp(0.2)))
    .collect();
    for m in [
        JawMuscle::AnteriorTemporalis,
        JawMuscle::SuperficialMasseter,
        JawMuscle::DeepMasseter,
        JawMuscle::MedialPterygoid,
    ] {
        muscles.push((m, ramp(0.05)));
    }
    let case = jaw_case("protrude-and-close", 0.0, muscles);
    let r = run_case(&base, &case, COMMUNICATION_STEP).unwrap();
    let m = r.metrics;
    eprintln!(
        "protruding and closing: lower incisor {:.2} mm forward, {:.2} mm up; audit: teeth {:.3} mm ({:.3} beyond rest), lips {:.3} mm; contacts {:.3} mm; |J - 1| {:.4}; {} halvings",
        m.jaw_incisor_protrusion_mm,
        m.jaw_incisor_height_mm,
        r.max_overlap.lip_teeth_mm,
        r.max_overlap.lip_teeth_beyond_rest_mm,
        r.max_overlap.lip_lip_mm,
        r.max_penetration_mm,
        r.max_volume_change,
        r.substeps
    );
    // Past the upper incisors' labial face (the overjet, 5 mm) and above their edge, under
    // the upper lip, which the lower-teeth contact keeps out of the lower incisors.
    assert!(m.jaw_incisor_protrusion_mm > 10.0 && m.jaw_incisor_height_mm > 0.0);
    assert!(
        r.max_overlap.lip_teeth_beyond_rest_mm < 0.3,
        "lips {:.3} mm into the teeth beyond rest",
        r.max_overlap.lip_teeth_beyond_rest_mm
    );
    assert!(r.max_volume_change < 0.05);
}

/// The occlusal stops are in the linearly implicit step's acceptance like the contacts. The
/// stability report's closer slam (`closerStep1 dampingPositivePart`, shortened: the openers at
/// 0.25 for 200 ms, then off and every elevator at 1.0; coarse level, 10 ms steps, the
/// positive-part damping) shuts the jaw within one communication step, and its molars meet
/// faster than the smallest sub-step resolves: checked, the step is refused naming the molar
/// stop; with both bounds off (the library's infinity) it is accepted with the molars deeper.
#[test]
fn the_occlusal_stops_are_bounded_by_the_step_acceptance() {
    let run = |checked: bool| {
        let mut cfg = coarse_jaw_config();
        cfg.materials.damping_positive_part = true;
        if !checked {
            cfg.solver.max_penetration = f64::INFINITY;
            cfg.solver.max_penetration_increase = f64::INFINITY;
        }
        let mut sim = Simulation::new(cfg).unwrap();
        let mut deepest = 0.0f64;
        for k in 0..23 {
            let t = k as f64 * COMMUNICATION_STEP;
            let (open, close) = if t < 0.2 - 1e-9 {
                (0.25, 0.0)
            } else {
                (0.0, 1.0)
            };
            for m in JawMuscle::ALL {
                let opener = matches!(
                    m,
                    JawMuscle::AnteriorDigastric | JawMuscle::InferiorLateralPterygoid
                );
                let elevator = !opener && m != JawMuscle::SuperiorLateralPterygoid;
                sim.set_jaw_activation(
                    m,
                    if opener {
                        open
                    } else if elevator {
                        close
                    } else {
                        0.0
                    },
                );
            }
            if let Err(e) = sim.advance(COMMUNICATION_STEP) {
                return Err((t, e.reason));
            }
            let stops = sim.model().stop_penetrations();
            deepest = deepest.max(stops.iter().fold(0.0f64, |m, s| m.max(s.1)));
        }
        Ok(deepest)
    };
    let checked = run(true);
    let unchecked = run(false);
    eprintln!("closer slam: checked {checked:?}, unchecked {unchecked:?}");
    // Measured (session 21): refused at 0.2 s, the molars 0.129 mm deeper in one step; unchecked
    // the molars 0.157 mm deep at the communication points that follow.
    let (t, reason) = checked.expect_err("the slam is refused");
    assert!(
        reason.contains("jaw-molar-stop") && t > 0.19,
        "{t} s: {reason}"
    );
    let deepest = unchecked.expect("without the bounds the slam is accepted");
    assert!(deepest > 0.1e-3, "molars {deepest} m deep");
}
