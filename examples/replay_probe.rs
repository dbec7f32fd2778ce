//! Diagnostic: replays the commands of an `examples/closed_loop.py --lips all --jaw-mm J --csv
//! FILE` run (columns t, target, u, v: u on every OO set, v on both openers) on the library with
//! the dynamic jaw, and prints per communication step the opening, the solver effort and, per
//! contact, the number of slave points with a positive multiplier, the multipliers' sum (N) and
//! the deepest penetration (mm). Session 12 found the multiplier passes' chatter with it (see
//! `SolverSettings::contact_iterations`).
//!
//! usage: `cargo run --release --example replay_probe -- FILE.csv LEVEL`; environment: ITER
//! (`solver.contact_iterations`, default 1), AUG (`solver.contact_augmentations`, default 0),
//! MAXERR (`solver.max_step_error`, mm), NEWTON (full Newton).
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::scene::JawMuscle;
use lipjaw::scene::{OoSet, SceneSpec};
use lipjaw::simulation::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let csv = std::fs::read_to_string(&args[1]).unwrap();
    let level = MeshLevel::from_index(args[2].parse().unwrap()).unwrap();
    let mut cfg = SimulationConfig {
        level,
        scene: SceneSpec {
            dynamic_jaw: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let defaults = cfg.solver;
    cfg.solver.contact_augmentations = std::env::var("AUG")
        .map(|s| s.parse().unwrap())
        .unwrap_or(defaults.contact_augmentations);
    cfg.solver.contact_iterations = std::env::var("ITER")
        .map(|s| s.parse().unwrap())
        .unwrap_or(defaults.contact_iterations);
    if let Ok(e) = std::env::var("MAXERR") {
        cfg.solver.max_step_error = e.parse::<f64>().unwrap() * 1e-3;
    }
    if std::env::var("NEWTON").is_ok() {
        cfg.solver.mode = lipjaw::config::IntegrationMode::FullNewton;
    }
    let mut sim = Simulation::new(cfg).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    for w in rows.windows(2) {
        let (u, v) = (w[0][2], w[0][3]);
        for s in OoSet::all() {
            sim.set_oo_activation(s, u);
        }
        sim.set_jaw_activation(JawMuscle::AnteriorDigastric, v);
        sim.set_jaw_activation(JawMuscle::InferiorLateralPterygoid, v);
        let st = sim.advance(w[1][0] - w[0][0]).unwrap();
        let m = sim.metrics();
        let mut line = format!(
            "t {:.2} u {:.3} A {:6.2} H {:5.2} steps {} halved {:?} solves {}",
            w[1][0],
            u,
            m.opening_area_mm2,
            m.opening_height_mm,
            st.internal_steps,
            st.substeps,
            st.newton_iterations
        );
        for c in sim.model().contributors() {
            let s = c.state();
            let act = s.iter().filter(|&&l| l > 0.0).count();
            let sum: f64 = s.iter().sum();
            line += &format!(
                " | {} n{} act{} sum{:.4} pen{:.3}",
                c.name(),
                s.len(),
                act,
                sum,
                c.max_penetration(sim.positions()) * 1e3
            );
        }
        println!("{line}");
    }
}
