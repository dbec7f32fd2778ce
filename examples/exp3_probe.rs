//! Diagnostic: where the lower lip goes when the jaw opens (experiment 3), against where the
//! mandible would carry it, and what the teeth contacts carry.
//!
//! usage: `cargo run --release --example exp3_probe -- CASE LEVEL [anatomyName=value ...]
//! [oo=LEVEL] [jaw=OPENER_LEVEL]` (CASE from experiments 1–3, e.g. jaw10 or U3L2; `oo` and `jaw`
//! replace the OO and opener ramp levels). Prints the metrics, the jaw coordinates, the contact
//! forces (augmented-Lagrangian multipliers, N) on the lower-lip nodes, the midsagittal column of
//! the lower face (rest → end, the position the mandible would carry it to, the fraction of the
//! jaw's descent it followed) and the lip margins along the mouth.
use lipjaw::Vec3;
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::jaw::{JawParams, Mandible};
use lipjaw::nalgebra::Point3;
use lipjaw::runner::drive_case;
use lipjaw::scene::find_case;
use lipjaw::simulation::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(|s| s.as_str()).unwrap_or("jaw10");
    let level =
        MeshLevel::from_index(args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0)).unwrap();
    let (_, mut case) = find_case(name).expect("a case of experiments 1-3");
    let mut cfg = SimulationConfig {
        level,
        scene: case.scene,
        ..Default::default()
    };
    for kv in &args[3..] {
        let (k, v) = kv.split_once('=').unwrap();
        if k == "oo" {
            case.oo_profile = lipjaw::scene::Profile::paper_ramp(v.parse().unwrap());
            continue;
        }
        if k == "jaw" {
            for (_, p) in case.jaw_muscles.iter_mut() {
                *p = lipjaw::scene::Profile::paper_ramp(v.parse().unwrap());
            }
            continue;
        }
        *cfg.anatomy.field_mut(k).unwrap() = v.parse().unwrap();
    }
    let mut sim = Simulation::new(cfg.clone()).unwrap();
    drive_case(&mut sim, &case, |_, _| Ok(())).unwrap();
    println!("{name}: {}", sim.metrics());
    let face = sim.face();
    let rest = &face.mesh.nodes;
    let x = sim.positions();
    let pose = if case.scene.dynamic_jaw {
        let q = sim.model().body_coordinates(0).to_vec();
        println!("jaw q = {:?}", q);
        Some(Mandible::new(&cfg.anatomy, JawParams::default()).pose(&q))
    } else {
        None
    };
    let moved = |p: Vec3| pose.map_or(p, |ps| (ps * Point3::from(p)).coords);
    // Contact multipliers (force per slave, N) by node.
    let mut lam: std::collections::HashMap<(String, usize), f64> = Default::default();
    for c in sim.model().contributors() {
        let st = c.state();
        let slaves: Vec<usize> = match c.name() {
            "lips-upper-teeth" | "lips-teeth" => face.deep_free_nodes.clone(),
            "lips-lower-teeth" => face
                .deep_free_nodes
                .iter()
                .copied()
                .filter(|&n| rest[n].y < 0.0)
                .collect(),
            _ => continue,
        };
        if slaves.len() != st.len() {
            continue;
        }
        let mut tot = 0.0;
        for (i, &n) in slaves.iter().enumerate() {
            lam.insert((c.name().to_string(), n), st[i]);
            tot += st[i];
        }
        println!("contact {}: total {:.4} N", c.name(), tot);
    }
    // Forces the supports exert on the tissue (N, y up), by group: the lower rim, the lateral
    // rim, the deep attachment (mandible); the skull's likewise.
    {
        let a = &cfg.anatomy;
        let r = a.arch_radius_mm * 1e-3;
        let mut groups: std::collections::BTreeMap<String, Vec<usize>> = Default::default();
        for (n, &p) in rest.iter().enumerate().take(face.face_nodes) {
            let role = face.node_role[n];
            if role == lipjaw::face::NodeRole::Free {
                continue;
            }
            let u = r * p.x.atan2(p.z + r) * 1e3;
            let g = if (p.y * 1e3 + a.face_bottom_mm).abs() < 1e-6
                || (p.y * 1e3 - a.face_top_mm).abs() < 1e-6
            {
                "bottom/top rim"
            } else if (u.abs() - a.face_half_width_mm).abs() < 1e-6 {
                "lateral rim"
            } else {
                "deep attachment"
            };
            // Deep (w = 0) when on the deep surface's radius (upper incisors or lower teeth).
            let rho = (p.x.powi(2) + (p.z + r).powi(2)).sqrt();
            let on_deep = (rho - r).abs() < 1e-7 || (rho - (r - a.overjet_mm * 1e-3)).abs() < 1e-7;
            let d = if on_deep { "deep" } else { "outer" };
            groups
                .entry(format!("{role:?} {g} {d}"))
                .or_default()
                .push(n);
        }
        for (g, ns) in &groups {
            let f = sim.model().reaction_force(ns);
            println!(
                "support {g} ({} nodes): F = ({:.3}, {:.3}, {:.3}) N",
                ns.len(),
                f.x,
                f.y,
                f.z
            );
        }
    }
    let mut lo_up = 0.0;
    let mut lo_lo = 0.0;
    for ((c, n), v) in &lam {
        if rest[*n].y < 0.0 && *v > 0.0 {
            if c == "lips-upper-teeth" || c == "lips-teeth" {
                lo_up += v;
                println!(
                    "  lower-lip node {n} on the upper teeth: rest ({:.1},{:.1},{:.1}) end ({:.1},{:.1},{:.1}) {:.4} N",
                    rest[*n].x * 1e3,
                    rest[*n].y * 1e3,
                    rest[*n].z * 1e3,
                    x[*n].x * 1e3,
                    x[*n].y * 1e3,
                    x[*n].z * 1e3,
                    v
                );
            } else {
                lo_lo += v;
            }
        }
    }
    println!("lower-lip nodes: {lo_up:.4} N on the upper teeth, {lo_lo:.4} N on the lower teeth");
    // Midline column, lower face (x == 0), by depth w.
    let mut mid: Vec<usize> = (0..face.face_nodes)
        .filter(|&n| rest[n].x.abs() < 1e-9 && rest[n].y <= 1e-9)
        .collect();
    mid.sort_by(|&a, &b| {
        rest[a]
            .z
            .total_cmp(&rest[b].z)
            .then(rest[b].y.total_cmp(&rest[a].y))
    });
    println!(
        "midline lower face: rest (y,z) -> end (y,z) | jaw-carried (y,z) | follow fraction dy/dy_jaw | role | contact N"
    );
    for &n in &mid {
        let (r, e, j) = (rest[n] * 1e3, x[n] * 1e3, moved(rest[n]) * 1e3);
        let f = if (j.y - r.y).abs() > 1e-6 {
            (e.y - r.y) / (j.y - r.y)
        } else {
            f64::NAN
        };
        let l: Vec<String> = ["lips-upper-teeth", "lips-lower-teeth", "lips-teeth"]
            .iter()
            .filter_map(|c| {
                lam.get(&(c.to_string(), n))
                    .map(|v| format!("{}:{:.4}", &c[5..], v))
            })
            .collect();
        println!(
            "  {:7.2} {:7.2} -> {:7.2} {:7.2} | {:7.2} {:7.2} | {:5.2} | {:?} | {}",
            r.y,
            r.z,
            e.y,
            e.z,
            j.y,
            j.z,
            f,
            face.node_role[n],
            l.join(" ")
        );
    }
    // Lower margin along the lip (skin and deep), and the upper margin.
    println!(
        "margins along x: x | upper y (rest->end) | lower skin y (rest->end, jaw) | lower deep y (rest->end, jaw)"
    );
    let nm = face.upper_margin_nodes.len();
    // Group the margin pairs by column (angle about the arch axis); per column the deepest and
    // the most superficial lower copies.
    let r = face.teeth.arch_radius;
    let mut by: std::collections::BTreeMap<i64, Vec<(usize, usize)>> = Default::default();
    for i in 0..nm {
        let (u, l) = (face.upper_margin_nodes[i], face.lower_margin_nodes[i]);
        let key = (rest[u].x.atan2(rest[u].z + r) * 1e4).round() as i64;
        by.entry(key).or_default().push((u, l));
    }
    for (_, v) in by {
        let rho = |n: usize| (rest[n].x.powi(2) + (rest[n].z + r).powi(2)).sqrt();
        let deep = v
            .iter()
            .min_by(|a, b| rho(a.1).total_cmp(&rho(b.1)))
            .unwrap();
        let skin = v
            .iter()
            .max_by(|a, b| rho(a.1).total_cmp(&rho(b.1)))
            .unwrap();
        let u = skin.0;
        println!(
            "  {:6.1} | {:6.2} -> {:6.2} | {:6.2} -> {:6.2} ({:6.2}) | {:6.2} -> {:6.2} ({:6.2})",
            rest[u].x * 1e3,
            rest[u].y * 1e3,
            x[u].y * 1e3,
            rest[skin.1].y * 1e3,
            x[skin.1].y * 1e3,
            moved(rest[skin.1]).y * 1e3,
            rest[deep.1].y * 1e3,
            x[deep.1].y * 1e3,
            moved(rest[deep.1]).y * 1e3,
        );
    }
}
