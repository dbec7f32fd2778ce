//! Midline section of one case: rest position (y, z) and displacement of every midline node within
//! 22 mm of the opening, in mm, with anatomy overrides: `cargo run --release --example
//! section_probe -- D2 0 [anatomyName=value ...]` (case, mesh level).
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
    drive_case(&mut sim, &case, |_, _| Ok(())).unwrap();
    println!("{name}: {}", sim.metrics());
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
