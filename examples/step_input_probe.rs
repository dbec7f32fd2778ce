//! Diagnostic: one OO set switched from 0 to 1 at rest (jaw at rest), then advanced by N
//! communication steps of H seconds; prints "Ok <internal steps> <halvings>" or where it failed.
//! Session 12 compared the contact iteration with plain rejection on every set with it.
//!
//! Session 15 ran it again with the damping on each element tangent's positive part.
//!
//! usage: `cargo run --release --example step_input_probe -- LEVEL upper.D3 H [N]`; environment:
//! ITER (`solver.contact_iterations`, default 1), POSITIVE_PART (set:
//! `material.dampingPositivePart = true`).
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::scene::OoSet;
use lipjaw::simulation::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level = MeshLevel::from_index(args[1].parse().unwrap()).unwrap();
    let mut cfg = SimulationConfig {
        level,
        ..Default::default()
    };
    cfg.solver.contact_iterations = std::env::var("ITER")
        .map(|s| s.parse().unwrap())
        .unwrap_or(cfg.solver.contact_iterations);
    cfg.materials.damping_positive_part = std::env::var("POSITIVE_PART").is_ok();
    let mut sim = Simulation::new(cfg).unwrap();
    let set = OoSet::all()
        .into_iter()
        .find(|s| s.to_string() == args[2])
        .unwrap();
    sim.set_oo_activation(set, 1.0);
    let h: f64 = args[3].parse().unwrap();
    let n: usize = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(1);
    let (mut steps, mut halved) = (0, 0);
    for _ in 0..n {
        match sim.advance(h) {
            Ok(s) => {
                steps += s.internal_steps;
                halved += s.substeps;
            }
            Err(e) => {
                println!("Err at {:.3}: {}", e.last_good_time, e.reason);
                return;
            }
        }
    }
    println!("Ok {steps} {halved}");
}
