//! The lip–teeth contacts of the dynamic-jaw scene (issue 4): the lower incisors move with the
//! mandible as a surface of their own, with no phantom copy of the upper incisors' face on them
//! and no jump in the gap where a node comes back over their tip (the cause of experiment 3's
//! transient penetration spikes).

use lipjaw::Vec3;
use lipjaw::anatomy::AnatomyParams;
use lipjaw::config::MeshLevel;
use lipjaw::contact::{ContactParams, SurfacePoint, TeethContact};
use lipjaw::face::{FaceModel, build_face};
use lipjaw::fem::ForceContributor;
use lipjaw::jaw::{JawParams, Mandible};
use lipjaw::nalgebra::Point3;
use lipjaw::simulation::teeth_contacts;

fn face() -> FaceModel {
    build_face(&AnatomyParams::default(), MeshLevel::Coarse).unwrap()
}

fn contact<'a>(all: &'a [TeethContact], name: &str) -> &'a TeethContact {
    all.iter().find(|c| c.name() == name).unwrap()
}

/// The lower-lip deep node nearest the midline at the lower incisor tip's height.
fn lower_lip_node(face: &FaceModel) -> usize {
    let rest = &face.mesh.nodes;
    *face
        .deep_free_nodes
        .iter()
        .filter(|&&n| rest[n].y < 0.0)
        .min_by(|&&a, &&b| rest[a].x.abs().total_cmp(&rest[b].x.abs()))
        .unwrap()
}

#[test]
fn a_node_coming_back_over_the_lower_incisor_tip_does_not_start_inside_them() {
    let face = face();
    let all = teeth_contacts(&face, true, ContactParams::default());
    let lower = contact(&all, "lips-lower-teeth");
    let jaw = Mandible::new(&face.anatomy, JawParams::default());
    let a = &face.anatomy;
    let tip = (a.upper_incisor_edge_mm + a.overbite_mm) * 1e-3;
    let labial = -a.overjet_mm * 1e-3; // the lower incisors' labial face at the midline
    let node = lower_lip_node(&face);
    // The node's own slave point: the lattice points between it and its neighbours cut through
    // the teeth as this one node is moved alone.
    let own = lower
        .slave_points()
        .iter()
        .position(|p| *p == SurfacePoint::node(node))
        .expect("the node is a slave point");
    for (s, theta) in [(0.0, 0.0), (0.002, 0.1), (0.005, 0.2), (0.008, 0.3)] {
        let pose = jaw.pose(&[s, theta]);
        let moved = |p: Vec3| (pose * Point3::from(p)).coords;
        // Everything moves with the jaw: every node keeps its rest gap.
        let mut x: Vec<Vec3> = face.mesh.nodes.iter().map(|&p| moved(p)).collect();
        assert!(lower.max_penetration(&x) < 1e-9);
        // A node in front of the lower incisors (between their labial face and the upper
        // incisors', where the full profile put the upper face) swept down over their tip: it
        // never touches them. The full profile cut off at the tip had it start 0.7·overjet deep.
        // Behind the labial face (the lip folded over the incisal edge) the penetration grows
        // continuously from zero as it comes down.
        for (depth, folded) in [(0.3 * labial, false), (labial - 5e-4, true)] {
            let mut prev = 0.0;
            for k in 0..=60 {
                let y = tip + 1.5e-3 - k as f64 * 5e-5;
                x[node] = moved(Vec3::new(0.0, y, depth));
                let pen = lower.penetrations(&x)[own];
                if folded {
                    assert!(
                        (pen - prev).abs() < 1e-4,
                        "θ {theta}: jump {prev} → {pen} m at y {y}"
                    );
                } else {
                    assert!(pen < 1e-9, "θ {theta}: {pen} m inside at y {y}");
                }
                prev = pen;
            }
            assert!(!folded || prev > 4e-4, "folded node ends {prev} m deep");
        }
    }
}

#[test]
fn at_rest_the_two_teeth_of_the_jaw_scene_are_the_surface_of_the_jaw_at_rest() {
    let face = face();
    let cp = ContactParams::default();
    let moving = teeth_contacts(&face, true, cp);
    let fixed = teeth_contacts(&face, false, cp);
    let (upper, lower) = (
        contact(&moving, "lips-upper-teeth"),
        contact(&moving, "lips-lower-teeth"),
    );
    let one = contact(&fixed, "lips-teeth");
    let node = lower_lip_node(&face);
    let mut x = face.mesh.nodes.clone();
    let r = face.anatomy.arch_radius_mm * 1e-3;
    // Points just outside, on and just inside the rest deep surface (the contact's working
    // range), from the lower gum up over the ramp.
    for j in 0..=40 {
        let y = -12e-3 + j as f64 * 3e-4;
        let (d, _, _) = face.teeth.setback(y);
        for depth in [-2e-4, 0.0, 1e-4] {
            let rho = r + d - depth;
            let t: f64 = 0.05;
            x[node] = Vec3::new(rho * t.sin(), y, rho * t.cos() - r);
            let both = upper.max_penetration(&x).max(lower.max_penetration(&x));
            let single = one.max_penetration(&x);
            assert!(
                (both - single).abs() < 1e-9,
                "y {y}, depth {depth}: {both} vs {single}"
            );
        }
    }
}
