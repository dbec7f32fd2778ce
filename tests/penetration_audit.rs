//! The interpenetration audit ([`lipjaw::contact::PenetrationAudit`]) finds overlaps that are
//! planted in the deformed mesh, reports none for the lips at rest, and costs little.

use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::contact::{ContactParams, PenetrationAudit};
use lipjaw::face::{FaceModel, build_face_part};
use lipjaw::simulation::teeth_contacts;
use lipjaw::{Vec3, anatomy::AnatomyParams};
use std::time::Instant;

fn face() -> FaceModel {
    let level = SimulationConfig::default().level;
    build_face_part(&AnatomyParams::default(), level, true).expect("default anatomy")
}

fn audit(face: &FaceModel) -> PenetrationAudit {
    PenetrationAudit::new(face, teeth_contacts(face, false, ContactParams::default()))
}

#[test]
fn at_rest_the_lips_do_not_overlap_and_the_chords_of_the_incisor_edge_are_measured() {
    let face = face();
    let a = audit(&face);
    let o = a.check(&face.mesh.nodes);
    // The cost of a check (a measurement, printed, not asserted: the machines are shared).
    let mut times: Vec<f64> = (0..21)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(a.check(std::hint::black_box(&face.mesh.nodes)));
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    eprintln!(
        "rest: lip-lip {:.4} mm, lips in the teeth {:.3} mm (beyond rest {:.4}); a check takes {:.2} ms (median of 21)",
        o.lip_lip_mm,
        o.lip_teeth_mm,
        o.lip_teeth_beyond_rest_mm,
        times[10] * 1e3
    );
    // The lips touch beyond the rest lens (coincident copies), which is not an overlap.
    assert!(o.lip_lip_mm < 1e-6, "{o:?}");
    assert_eq!(o.lip_teeth_beyond_rest_mm, 0.0);
    // The deep surface's nodes lie on the teeth (off them by the arch's sag between their
    // columns, so that the faces across the arch do not chord into it), and lateral of the
    // margin's clearance a node
    // row lies on the upper incisal edge, so its faces do not chord the edge (1.7 mm without
    // that row); what is left is the faces' sag over the convex bends of the profile: 0.086 mm
    // on the audit's 0.25 mm probes near the crest (see the next test).
    assert!(o.lip_teeth_mm < 0.1, "{o:?}");
}

#[test]
fn at_rest_the_deep_faces_keep_out_of_the_teeth_on_every_level() {
    // The audit probes the deep faces at half the spacing of the teeth contact's slave points
    // (0.25 mm near the incisal crest): at rest what it finds is the faces' chord below the
    // crest, 0.19 mm below the edge between two columns, where the deep surface leaves the
    // edge along the vestibule line (its own tolerance 0.1 mm in the section) and the faces
    // chord the arch besides: 0.123, 0.117, 0.106 mm on levels 1–3 with the nodes on the teeth
    // (session 19); with the deep surface standing off by the arch's sag between its columns
    // (session 20) 0.342, 0.086, 0.095, 0.095 mm on levels 0–3. The coarse level's 3.7 mm
    // columns let the edge row rise onto the edge within one column interval at the mouth
    // corners, and that face crossed the crest diagonally; since session 23 the generator lifts
    // the faces still deeper than the tolerance off the teeth (14 nodes on level 0, by at most
    // 0.27 mm; none on levels 1–3, which are unchanged): 0.093 mm on level 0. The contact takes
    // each slave point's rest depth as its zero, so the rest posture carries no contact force,
    // and the runs' audit reports the depth beyond rest besides.
    for level in MeshLevel::ALL {
        let face = build_face_part(&AnatomyParams::default(), level, false).expect("default");
        let o = audit(&face).check(&face.mesh.nodes);
        let r = face.report;
        eprintln!(
            "{level:?}: lips in the teeth at rest {:.3} mm; {} deep nodes lifted, by at most {:.3} mm",
            o.lip_teeth_mm, r.lifted_nodes, r.max_lift_mm
        );
        assert!(o.lip_lip_mm < 1e-6, "{level:?}: {o:?}");
        assert!(o.lip_teeth_mm < 0.1, "{level:?}: {o:?}");
        if level == MeshLevel::Coarse {
            assert!(r.lifted_nodes > 0 && r.max_lift_mm < 0.3, "{r:?}");
        } else {
            // The analytic placement suffices: the default anatomy's levels 1–3 are the meshes
            // of session 20.
            assert_eq!(r.lifted_nodes, 0, "{level:?}");
        }
    }
}

#[test]
fn at_rest_the_deep_faces_keep_out_of_the_teeth_whatever_the_incisal_edge() {
    // Session 18's known limitation (`edge_row` in the generator): where the edge row stops
    // short of the edge it stays on the teeth below it and its faces cut in, 0.35 mm at level 1
    // for `upperIncisorEdge` 0 and 0.80 mm for −1. The lift takes them off the teeth, by at
    // most 0.5 mm per node (session 23, levels 0 / 1: 0.095 / 0.095 mm at rest for 0 mm,
    // 0.263 / 0.26 mm for −1 mm where the cap stops it, 0.096 / 0.093 mm for −4 mm).
    for (edge, bound) in [(0.0, 0.1), (-1.0, 0.3), (-4.0, 0.1)] {
        let a = AnatomyParams {
            upper_incisor_edge_mm: edge,
            ..AnatomyParams::default()
        };
        for level in [MeshLevel::Coarse, MeshLevel::Default] {
            let face = build_face_part(&a, level, false).expect("valid anatomy");
            let o = audit(&face).check(&face.mesh.nodes);
            eprintln!(
                "upperIncisorEdge {edge} mm, {level:?}: {:.3} mm at rest; {} nodes lifted, by at most {:.3} mm; min scaled Jacobian {:.3}",
                o.lip_teeth_mm,
                face.report.lifted_nodes,
                face.report.max_lift_mm,
                face.report.min_scaled_jacobian
            );
            assert!(o.lip_teeth_mm < bound, "edge {edge}, {level:?}: {o:?}");
            assert!(face.report.max_lift_mm <= 0.5 + 1e-9, "{:?}", face.report);
            assert!(o.lip_lip_mm < 1e-6, "edge {edge}, {level:?}: {o:?}");
        }
    }
}

#[test]
fn a_lower_lip_pushed_into_the_upper_one_is_found_at_its_depth() {
    let face = face();
    let a = audit(&face);
    // Every node below the opening that is no upper-side node rises by 0.5 mm: where the lips
    // touch at rest the lower lip's margin now lies 0.5 mm inside the upper lip.
    let upper_side: std::collections::HashSet<usize> = face
        .mesh
        .elements
        .iter()
        .filter(|e| e.iter().map(|&n| face.mesh.nodes[n].y).sum::<f64>() > 0.0)
        .flat_map(|e| e.iter().copied())
        .collect();
    let mut x = face.mesh.nodes.clone();
    for (n, p) in x.iter_mut().enumerate() {
        if p.y <= 0.0 && !upper_side.contains(&n) {
            p.y += 0.5e-3;
        }
    }
    let o = a.check(&x);
    eprintln!("lower lip raised 0.5 mm: {o:?}");
    assert!(
        (o.lip_lip_mm - 0.5).abs() < 0.02,
        "lip-lip overlap {} mm, planted 0.5",
        o.lip_lip_mm
    );
}

#[test]
fn deep_faces_pushed_into_the_teeth_are_found_beyond_their_rest_depth() {
    let face = face();
    let a = audit(&face);
    // Every free deep node moves 0.3 mm towards the arch axis (into the teeth).
    let r = face.teeth.arch_radius;
    let axis = Vec3::new(0.0, 0.0, -r);
    let mut x = face.mesh.nodes.clone();
    for &n in &face.deep_free_nodes {
        let mut d = x[n] - axis;
        d.y = 0.0;
        x[n] -= d.normalize() * 0.3e-3;
    }
    let o = a.check(&x);
    eprintln!("deep surface pushed 0.3 mm: {o:?}");
    assert!(
        (o.lip_teeth_beyond_rest_mm - 0.3).abs() < 0.02,
        "{} mm beyond rest, planted 0.3",
        o.lip_teeth_beyond_rest_mm
    );
    assert!(o.lip_teeth_mm >= o.lip_teeth_beyond_rest_mm);
}

#[test]
fn without_teeth_the_teeth_half_of_the_audit_is_zero() {
    let face = face();
    let a = PenetrationAudit::new(&face, Vec::new());
    let o = a.check(&face.mesh.nodes);
    assert_eq!((o.lip_teeth_mm, o.lip_teeth_beyond_rest_mm), (0.0, 0.0));
}
