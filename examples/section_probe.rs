//! Midline section of one case: rest position (y, z) and displacement of every midline node within
//! 22 mm of the opening, in mm, and the lip opening's outline in the frontal projection at rest
//! and at the end (x and the uncovered y interval of one scan line per mm), with anatomy
//! overrides: `cargo run --release --example section_probe -- D2 0 [anatomyName=value ...]`
//! (case, mesh level).
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::runner::drive_case;
use lipjaw::scene::find_case;
use lipjaw::simulation::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = &args[1];
    let level = MeshLevel::from_index(args[2].parse().unwrap()).unwrap();
    let (_, case) = find_case(name).expect("a case of experiments 1-3");
    let mut cfg = SimulationConfig {
        level,
        scene: case.scene,
        ..Default::default()
    };
    for kv in &args[3..] {
        let (k, v) = kv.split_once('=').unwrap();
        *cfg.anatomy.field_mut(k).unwrap() = v.parse().unwrap();
    }
    let mut sim = Simulation::new(cfg).unwrap();
    let rest_outline = sim.opening_profile();
    drive_case(&mut sim, &case, |_, _| Ok(())).unwrap();
    println!("{name}: {}", sim.metrics());
    println!("opening outline at rest:");
    print_outline(&rest_outline);
    println!("opening outline at the end:");
    print_outline(&sim.opening_profile());
    let face = sim.face();
    let rest = &face.mesh.nodes;
    let x = sim.positions();
    let mut mid: Vec<usize> = (0..face.face_nodes)
        .filter(|&n| rest[n].x.abs() < 1e-9)
        .collect();
    mid.sort_by(|&a, &b| {
        (rest[a].y, rest[a].z)
            .partial_cmp(&(rest[b].y, rest[b].z))
            .unwrap()
    });
    println!("midline: rest (y z) -> disp (dy dz) mm");
    for n in mid {
        let (r, p) = (rest[n] * 1e3, x[n] * 1e3);
        if r.y.abs() < 22.0 {
            println!(
                "  y {:6.2} z {:6.2} -> dy {:+6.2} dz {:+6.2}",
                r.y,
                r.z,
                p.y - r.y,
                p.z - r.z
            );
        }
    }
}

/// Scan lines are 0.02 mm apart; one per mm is printed, and the last.
fn print_outline(rows: &[(f64, f64, f64)]) {
    println!("  x mm | y low .. y high | height");
    let last = rows.len().saturating_sub(1);
    for (i, &(x, lo, hi)) in rows.iter().enumerate() {
        if i % 50 == 0 || i == last {
            println!("  {x:7.2} | {lo:6.2} .. {hi:6.2} | {:5.2}", hi - lo);
        }
    }
}
