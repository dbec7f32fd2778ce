//! Experiments 1 and 2 at the default mesh level, through the same runner as the FMU: every
//! finding of the reference study is checked, and the findings our model does not reproduce are
//! listed (with the measured numbers in the README) so that this test fails both when a
//! reproduced finding breaks and when a known disagreement disappears.
//!
//! Heavy: run in release mode (`scripts/test` does).

use lipjaw::config::SimulationConfig;
use lipjaw::findings::{self, Finding};
use lipjaw::metrics::LipMetrics;
use lipjaw::runner::{COMMUNICATION_STEP, CaseResult, run_case};
use lipjaw::scene::{Case, experiment};

/// Findings of experiments 1–2 that our procedural anatomy does not reproduce (see README,
/// "Agreement with the paper"). Keep in sync with the measured tables.
const KNOWN_DISAGREEMENTS: &[&str] = &[
    "T1.superficial_no_upper_protrusion",
    "T1.superficial_closes",
    "T1.middle_area_peaks_at_ring3",
    "T2.lower_protrudes_more",
    "T2.lower_outward",
];

fn run_all(cases: Vec<Case>) -> Vec<CaseResult> {
    let base = SimulationConfig::default();
    let chunks: Vec<Vec<Case>> = {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for (i, c) in cases.into_iter().enumerate() {
            if i % 2 == 0 { a.push(c) } else { b.push(c) }
        }
        vec![a, b]
    };
    let mut out: Vec<CaseResult> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks
            .iter()
            .map(|chunk| {
                let base = base.clone();
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|c| {
                            run_case(&base, c, COMMUNICATION_STEP)
                                .unwrap_or_else(|e| panic!("{}: {e}", c.name))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

fn named(r: &[CaseResult]) -> Vec<(String, LipMetrics)> {
    r.iter().map(|r| (r.name.clone(), r.metrics)).collect()
}

#[test]
fn experiments_1_and_2_reproduce_the_findings_or_report_the_disagreement() {
    let r1 = run_all(experiment(1).unwrap());
    let r2 = run_all(experiment(2).unwrap());
    for r in r1.iter().chain(&r2) {
        eprintln!(
            "{:5} Pu {:6.2} Pl {:6.2} W {:6.2} H {:5.2} A {:6.1}  dV {:.4} pen {:.4} mm  {:.2} s",
            r.name,
            r.metrics.upper_protrusion_mm,
            r.metrics.lower_protrusion_mm,
            r.metrics.opening_width_mm,
            r.metrics.opening_height_mm,
            r.metrics.opening_area_mm2,
            r.max_volume_change,
            r.max_penetration_mm,
            r.wall_s
        );
        // Contact is real and volume is nearly preserved: the issue's ≤ 0.1 mm of penetration.
        // (The lip–lip node pairs reached 0.11 mm of vertical overlap in the all-layer cases
        // U3L3 and U4L3 with the full-width rest lens, where the lower lip protrudes past the
        // upper and the pairs shear, so this bound was 0.15 mm until session 8; with the
        // session-8 anatomy every case of experiments 1–2 stays under 0.05 mm.)
        assert!(
            r.max_penetration_mm <= 0.1,
            "{}: penetration {} mm",
            r.name,
            r.max_penetration_mm
        );
        assert!(
            r.max_volume_change < 0.05,
            "{}: volume change {}",
            r.name,
            r.max_volume_change
        );
        let m = &r.metrics;
        assert!(m.closed == (m.opening_area_mm2 == 0.0));
        // The audit in the deformed mesh (not the contacts' own gaps), probing the deep faces
        // between the teeth contact's slave points: the 0.1 mm beyond the rest chords.
        // With the nodes alone as slaves the faces chorded across the incisal crest by up to
        // 1.24 mm more than at rest (U4L2, session 18); with the slave lattice (session 19) every
        // run stays within 0.09 mm (U3L3 0.090, D4 0.081 mm). Since session 20 (the deep
        // surface off the teeth by the arch's sag) within 0.079 mm beyond rest (U4L2) and
        // 0.095 mm in all (D2; 0.123 mm at rest before).
        assert!(
            r.max_overlap.lip_teeth_beyond_rest_mm <= 0.1 && r.max_overlap.lip_teeth_mm <= 0.1,
            "{}: lips {:.3} mm into the teeth, {:.3} mm beyond their rest chords",
            r.name,
            r.max_overlap.lip_teeth_mm,
            r.max_overlap.lip_teeth_beyond_rest_mm
        );
    }
    // The lips against each other, audited in the deformed mesh: the 0.1 mm. Beyond the
    // rest lens the single rings slide the lips past each other and the margin node pairs
    // shear; without the interior contact S2 overlapped by 0.40 mm, D1 and M2 by 0.11 and
    // 0.10 mm (session 16). With it every run stays within 0.04 mm at level 1 (session 17: S2
    // 0.038, M2 0.035 mm).
    for r in r1.iter().chain(&r2) {
        eprintln!(
            "{:5} audited overlap: lip-lip {:.3} mm, teeth {:.3} mm ({:.3} beyond rest)",
            r.name,
            r.max_overlap.lip_lip_mm,
            r.max_overlap.lip_teeth_mm,
            r.max_overlap.lip_teeth_beyond_rest_mm
        );
        let o = r.max_overlap.lip_lip_mm;
        assert!(o <= 0.1, "{}: the lips overlap by {o:.3} mm", r.name);
    }
    let mut all: Vec<Finding> = findings::experiment1(&named(&r1));
    all.extend(findings::experiment2(&named(&r2), &named(&r1)));
    let mut failing = Vec::new();
    for f in &all {
        eprintln!(
            "[{}] {}: {} — {}",
            if f.holds { "holds" } else { "FAILS" },
            f.id,
            f.statement,
            f.detail
        );
        if !f.holds {
            failing.push(f.id);
        }
    }
    assert_eq!(
        failing, KNOWN_DISAGREEMENTS,
        "the set of findings we do not reproduce changed"
    );
}
