//! Diagnostic: how the two lip halves interact. For each case it runs the upper
//! half alone, the lower half alone and both (all layers, the paper's protocol), with and
//! without lip–lip contact, and prints Pu, Pl, W, H, A.
//! usage: `cargo run --release --example half_coupling -- LEVEL [anatomyName=value ...]`
//! (environment: CASES, comma-separated case names of experiments 1–2, default experiment 2's;
//! FRONT prints the most anterior upper-lip node; NOTEETH leaves the lip–teeth contact out).
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::scene::{LipHalf, find_case};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level = MeshLevel::from_index(args[1].parse().unwrap()).unwrap();
    let mut base = SimulationConfig {
        level,
        ..Default::default()
    };
    for kv in &args[2..] {
        let (k, v) = kv.split_once('=').unwrap();
        *base.anatomy.field_mut(k).unwrap() = v.parse().unwrap();
    }
    let names = std::env::var("CASES").unwrap_or("U3L2,U3L3,U4L2,U4L3".into());
    for name in names.split(',') {
        let (_, case) = find_case(name).unwrap();
        for contact in [true, false] {
            for (label, keep) in [
                ("both", None),
                ("upper", Some(LipHalf::Upper)),
                ("lower", Some(LipHalf::Lower)),
            ] {
                let mut c = case.clone();
                c.scene.lip_lip_contact = contact;
                if std::env::var("NOTEETH").is_ok() {
                    c.scene.lip_teeth_contact = false;
                }
                if let Some(h) = keep {
                    c.oo_sets.retain(|s| s.half == h);
                }
                let cfg = SimulationConfig {
                    scene: c.scene,
                    ..base.clone()
                };
                let mut sim = lipjaw::simulation::Simulation::new(cfg).unwrap();
                lipjaw::runner::drive_case(&mut sim, &c, |_, _| Ok(())).unwrap();
                // The mouth corner: the face node nearest (half the mouth width, 0, front).
                let rest = sim.model().rest_positions();
                let half_w = base.anatomy.mouth_width_mm * 0.5e-3;
                let corner = (0..rest.len())
                    .filter(|&n| rest[n].x > 0.0)
                    .min_by(|&a, &b| {
                        let d = |n: usize| {
                            (rest[n].x - half_w).powi(2) + rest[n].y.powi(2) - 1e-3 * rest[n].z
                        };
                        d(a).partial_cmp(&d(b)).unwrap()
                    })
                    .unwrap();
                let u = (sim.model().positions()[corner] - rest[corner]) * 1e3;
                // The most anterior upper-lip point at rest and at the end.
                let x = sim.model().positions();
                let lip = &sim.face().upper_lip_nodes;
                let front = |p: &[lipjaw::Vec3]| {
                    *lip.iter()
                        .max_by(|&&a, &&b| p[a].z.total_cmp(&p[b].z))
                        .unwrap()
                };
                let (r0, r1) = (front(rest), front(x));
                if std::env::var("FRONT").is_ok() {
                    for (what, n) in [("rest front", r0), ("end front", r1)] {
                        let (p, d) = (rest[n] * 1e3, (x[n] - rest[n]) * 1e3);
                        println!(
                            "    {what}: node {n} at rest ({:.1},{:.1},{:.1}) moves ({:+.2},{:+.2},{:+.2})",
                            p.x, p.y, p.z, d.x, d.y, d.z
                        );
                    }
                }
                println!(
                    "{name} {label:5} lip-lip {contact:5}: {} | corner ({:.1},{:.1},{:.1}) moves ({:+.2},{:+.2},{:+.2})",
                    sim.metrics(),
                    rest[corner].x * 1e3,
                    rest[corner].y * 1e3,
                    rest[corner].z * 1e3,
                    u.x,
                    u.y,
                    u.z
                );
            }
        }
    }
}
