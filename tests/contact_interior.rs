//! The contact that keeps slave nodes out of a volume ([`lipjaw::contact::InteriorContact`]):
//! the depth and direction of a planted node, no force on or outside the surface, a gradient
//! that is the energy's derivative, and a slave never inside the elements it belongs to.

use lipjaw::Vec3;
use lipjaw::contact::{ContactParams, InteriorContact};
use lipjaw::fem::ForceContributor;
use lipjaw::mesh::HEX_FACES;
mod contact_common;
use contact_common::SparseSink;

/// A master block of two cubes of edge `a` side by side along x (nodes 0–11), its ten exterior
/// quads, and a slave node (index 12) at `slave`.
fn block(a: f64, slave: Vec3) -> (Vec<Vec3>, Vec<[usize; 8]>, Vec<[usize; 4]>) {
    let id = |i: usize, j: usize, k: usize| i + 3 * j + 6 * k;
    let mut x = vec![Vec3::zeros(); 12];
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                x[id(i, j, k)] = Vec3::new(i as f64, j as f64, k as f64) * a;
            }
        }
    }
    let elements: Vec<[usize; 8]> = (0..2)
        .map(|i| {
            [
                id(i, 0, 0),
                id(i + 1, 0, 0),
                id(i + 1, 1, 0),
                id(i, 1, 0),
                id(i, 0, 1),
                id(i + 1, 0, 1),
                id(i + 1, 1, 1),
                id(i, 1, 1),
            ]
        })
        .collect();
    // Every element face but the one the cubes share (element 0's +x face, element 1's −x).
    let mut quads = Vec::new();
    for (ei, e) in elements.iter().enumerate() {
        for (fi, f) in HEX_FACES.iter().enumerate() {
            if (ei == 0 && fi == 5) || (ei == 1 && fi == 4) {
                continue;
            }
            quads.push(f.map(|i| e[i]));
        }
    }
    x.push(slave);
    (x, elements, quads)
}

fn params() -> ContactParams {
    ContactParams {
        penalty: 1e9,
        ..ContactParams::default()
    }
}

fn contact(x: &[Vec3], elements: &[[usize; 8]], quads: &[[usize; 4]]) -> InteriorContact {
    InteriorContact::new(
        "t",
        vec![12],
        &[4e-6],
        elements.to_vec(),
        quads.to_vec(),
        x,
        params(),
    )
}

fn evaluate(c: &mut InteriorContact, x: &[Vec3]) -> (f64, SparseSink) {
    let mut s = SparseSink::default();
    let e = c.add_contributions(x, &mut s);
    (e, s)
}

#[test]
fn a_node_inside_is_pushed_out_through_the_nearest_face() {
    // 0.3 mm under the top face of the first cube, nearer to it than to any other face.
    let (x, el, q) = block(2e-3, Vec3::new(1.3e-3, 1.1e-3, 1.7e-3));
    let mut c = contact(&x, &el, &q);
    let depth = c.penetrations(&x);
    assert_eq!(depth.len(), 1);
    assert!((depth[0] - 0.3e-3).abs() < 1e-12, "depth {depth:?}");
    assert_eq!(c.max_penetration(&x), depth[0]);
    let (e, s) = evaluate(&mut c, &x);
    assert!(e > 0.0);
    // The force on the slave (−gradient) points up (+z), along the face normal only.
    let g = s.g[&12];
    assert!(g.z < 0.0 && g.x.abs() < 1e-12 * g.z.abs() && g.y.abs() < 1e-12 * g.z.abs());
    // Linear beyond the onset: f = k (d − δ/2).
    let k = 1e9 * 4e-6;
    let want = k * (0.3e-3 - 0.5 * params().onset_width);
    assert!((-g.z - want).abs() < 1e-9 * want, "{} vs {want}", -g.z);
    // Equal and opposite on the top face's nodes.
    let total: Vec3 = s.g.values().sum();
    assert!(total.norm() < 1e-12 * g.norm(), "net force {total}");
}

#[test]
fn on_or_outside_the_surface_there_is_no_contact() {
    for p in [
        Vec3::new(1.3e-3, 1.1e-3, 2.0e-3), // on the top face
        Vec3::new(1.3e-3, 1.1e-3, 2.1e-3), // above it
        Vec3::new(4.5e-3, 1.0e-3, 1.0e-3), // beside the block
    ] {
        let (x, el, q) = block(2e-3, p);
        let mut c = contact(&x, &el, &q);
        assert_eq!(c.penetrations(&x), vec![0.0], "at {p}");
        let (e, s) = evaluate(&mut c, &x);
        assert_eq!(e, 0.0);
        assert!(s.g.is_empty() && s.h.is_empty());
    }
}

#[test]
fn the_gradient_is_the_energy_derivative_and_the_tangent_its_normal_part() {
    // Inside the second cube near its +x face, the block slightly warped.
    let (mut x, el, q) = block(2e-3, Vec3::new(3.6e-3, 0.9e-3, 1.2e-3));
    x[2].x += 1e-4;
    x[8].x -= 5e-5;
    let mut c = contact(&x, &el, &q);
    let (_, s) = evaluate(&mut c, &x);
    assert!(!s.g.is_empty());
    let h = 1e-9;
    for node in [12, 2, 5, 8, 11] {
        for d in 0..3 {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[node][d] += h;
            xm[node][d] -= h;
            let fd = (evaluate(&mut c, &xp).0 - evaluate(&mut c, &xm).0) / (2.0 * h);
            let an = s.g.get(&node).map_or(0.0, |g| g[d]);
            assert!(
                (fd - an).abs() <= 1e-6 * s.g[&12].norm(),
                "node {node} dir {d}: fd {fd} vs {an}"
            );
        }
    }
    // The slave's own block: df · n nᵀ, n the direction of the force (df = k beyond the onset).
    let n = -s.g[&12].normalize();
    let k = 1e9 * 4e-6;
    let want = n * n.transpose() * k;
    assert!((s.h[&(12, 12)] - want).norm() < 1e-9 * k);
    // Every block written is in the declared pattern.
    let mut pairs = Vec::new();
    c.coupling_pairs(&mut pairs);
    for &(i, j) in s.h.keys() {
        assert!(
            i == j || pairs.contains(&(i, j)) || pairs.contains(&(j, i)),
            "block ({i}, {j}) undeclared"
        );
    }
}

#[test]
fn a_slave_is_never_inside_an_element_it_belongs_to() {
    // Node 1 (a corner of both cubes' bottom edge) is the slave and is moved into the first
    // cube: it belongs to both, so neither counts (that is an inverted element, not contact).
    let (mut x, el, q) = block(2e-3, Vec3::zeros());
    x[1] = Vec3::new(1.0e-3, 1.0e-3, 1.0e-3);
    let mut c = InteriorContact::new("t", vec![1], &[4e-6], el, q, &x, params());
    assert_eq!(c.penetrations(&x), vec![0.0]);
    assert_eq!(evaluate(&mut c, &x).0, 0.0);
}

#[test]
fn a_node_beyond_the_depth_search_is_reported_lost() {
    // The centre of a 6 mm cube is 3 mm from every face, beyond the 2 mm search: no force (no
    // direction to push), and the step's checks see it at the search depth.
    let (x, el, q) = block(6e-3, Vec3::new(3e-3, 3e-3, 3e-3));
    let mut c = contact(&x, &el, &q);
    assert_eq!(
        c.penetrations(&x),
        vec![lipjaw::contact::audit::DEPTH_SEARCH]
    );
    assert_eq!(evaluate(&mut c, &x).0, 0.0);
}

/// The face's two interior contacts are mirror-symmetric: lips pressed into each other by a
/// mirror-symmetric displacement get mirrored forces (the full model keeps its symmetry, and the
/// half model's midline nodes feel no force across the plane).
#[test]
fn the_face_contacts_are_mirror_symmetric() {
    use lipjaw::anatomy::AnatomyParams;
    use lipjaw::config::MeshLevel;
    use lipjaw::face::build_face;
    let face = build_face(&AnatomyParams::default(), MeshLevel::Coarse).unwrap();
    let rest = &face.mesh.nodes;
    // The mirror image of every node, by rest position (to a nanometre) and, where the margins
    // touch at rest and an upper and a lower node share a position, by lip.
    let upper: std::collections::HashSet<usize> = face.upper_margin_nodes.iter().copied().collect();
    let key = |p: &Vec3, n: usize| {
        let k = [p.x, p.y, p.z].map(|v| (v * 1e9).round() as i64);
        (k, upper.contains(&n))
    };
    let index: std::collections::HashMap<([i64; 3], bool), usize> = rest
        .iter()
        .enumerate()
        .map(|(i, p)| (key(p, i), i))
        .collect();
    let mirror: Vec<usize> = (0..rest.len())
        .map(|n| index[&key(&Vec3::new(-rest[n].x, rest[n].y, rest[n].z), n)])
        .collect();
    // The upper margin pushed 1 mm down into the lower lip and 0.5 mm sideways away from the
    // midline (the lips' shear), mirror-symmetrically.
    let mut x = rest.clone();
    for &n in &face.upper_margin_nodes {
        let p = rest[n];
        x[n] = p + Vec3::new(5e-4 * (p.x / 5e-3).clamp(-1.0, 1.0), -1e-3, 0.0);
    }
    let params = ContactParams {
        penalty: 1e9,
        pair_radius: 3e-3,
        ..ContactParams::default()
    };
    let mut total = SparseSink::default();
    let mut active = 0;
    for mut c in lipjaw::simulation::lip_interior_contacts(&face, params) {
        active += c.penetrations(&x).iter().filter(|&&d| d > 0.0).count();
        c.add_contributions(&x, &mut total);
    }
    assert!(active > 10, "only {active} slaves inside the other lip");
    let scale = total.g.values().map(|g| g.norm()).fold(0.0, f64::max);
    for (&n, g) in &total.g {
        let m = total.g.get(&mirror[n]).copied().unwrap_or_else(Vec3::zeros);
        let want = Vec3::new(-g.x, g.y, g.z);
        assert!(
            (m - want).norm() <= 1e-9 * scale,
            "node {n} at {:?}: {g} against its mirror's {m}",
            rest[n]
        );
    }
}

#[test]
fn a_node_on_a_face_between_master_elements_or_on_a_symmetry_plane_is_inside() {
    // On the face the two cubes share (x = 2 mm), 0.4 mm under the top: inside the block.
    let (x, el, q) = block(2e-3, Vec3::new(2e-3, 1.0e-3, 1.6e-3));
    let c = contact(&x, &el, &q);
    assert!((c.penetrations(&x)[0] - 0.4e-3).abs() < 1e-12);
    // The half model: the block's x = 0 face is the symmetry plane, not exterior. A slave held
    // on it is inside the (mirrored) block, 0.3 mm under the top.
    let (x, el, q) = block(2e-3, Vec3::new(0.0, 1.0e-3, 1.7e-3));
    let half: Vec<[usize; 4]> = q
        .into_iter()
        .filter(|f| f.iter().any(|&n| x[n].x != 0.0))
        .collect();
    let mut c = contact(&x, &el, &half);
    assert!((c.penetrations(&x)[0] - 0.3e-3).abs() < 1e-12);
    let (_, s) = evaluate(&mut c, &x);
    assert!(s.g[&12].z < 0.0 && s.g[&12].x == 0.0);
}

#[test]
fn a_master_node_as_slave_is_measured_to_the_exterior_it_does_not_belong_to() {
    // Node 0 (a corner of the first cube only, as the two lips share nodes at the mouth corners)
    // moved into the second cube's centre: inside it, 1 mm from its faces. The quads on node 0
    // follow it, so it is at distance zero from them; they are not its master surface.
    let (mut x, el, q) = block(2e-3, Vec3::zeros());
    x[0] = Vec3::new(3e-3, 1e-3, 1e-3);
    let mut c = InteriorContact::new(
        "t",
        vec![0],
        &[4e-6],
        el,
        q,
        &block(2e-3, Vec3::zeros()).0,
        params(),
    );
    assert!(
        (c.penetrations(&x)[0] - 1e-3).abs() < 1e-12,
        "{:?}",
        c.penetrations(&x)
    );
    assert!(evaluate(&mut c, &x).0 > 0.0);
}
