//! Diagnostic: a fast U3L2 ramp (0 → 0.5 over RAMP_S s, held to 2·RAMP_S; 0 keeps the case's
//! own protocol) at one mesh level. After every communication step it prints the local error
//! estimate (h/2)·max‖vₙ₊₁ − vₙ‖ over the communication step, the metrics and the element with
//! the smallest corner Jacobian ratio (session 10: the level-0 fast ramp's inverted element).
//!
//! usage: `cargo run --release --example ramp_probe -- LEVEL RAMP_S [anatomyName=value ...]`;
//! environment: CASE (default U3L2), COMM (communication step, s; default 0.005), STEP
//! (solver.step_size, s), MAXERR (solver.max_step_error, mm), NEWTON (full Newton), NODE (print
//! one node's displacement), WATCH (print one element's nodes).
use lipjaw::Vec3;
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::runner::{apply_inputs, grid_step};
use lipjaw::scene::{Profile, find_case};
use lipjaw::simulation::Simulation;

/// Smallest det(∂x/∂X) over the eight corners of hexahedron `e` (trilinear map).
fn corner_j(rest: &[Vec3], x: &[Vec3], e: &[usize; 8]) -> f64 {
    use lipjaw::fem::hex8::shape_gradients;
    use lipjaw::mesh::HEX_NODE_COORDS;
    let mut worst = f64::INFINITY;
    for p in HEX_NODE_COORDS {
        let grads = shape_gradients(&p);
        let jac = |pos: &[Vec3]| {
            let mut m = lipjaw::nalgebra::Matrix3::<f64>::zeros();
            for (a, g) in grads.iter().enumerate() {
                let n = pos[e[a]];
                for i in 0..3 {
                    for j in 0..3 {
                        m[(i, j)] += n[i] * g[j];
                    }
                }
            }
            m.determinant()
        };
        worst = worst.min(jac(x) / jac(rest));
    }
    worst
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level = MeshLevel::from_index(args[1].parse().unwrap()).unwrap();
    let ramp: f64 = args[2].parse().unwrap();
    let name = std::env::var("CASE").unwrap_or("U3L2".into());
    let (_, mut case) = find_case(&name).unwrap();
    if ramp > 0.0 {
        case.oo_profile = Profile(vec![(0.0, 0.0), (ramp, 0.5), (2.0 * ramp, 0.5)]);
        case.duration = 2.0 * ramp;
    }
    let mut cfg = SimulationConfig {
        level,
        scene: case.scene,
        ..Default::default()
    };
    if std::env::var("NEWTON").is_ok() {
        cfg.solver.mode = lipjaw::config::IntegrationMode::FullNewton;
    }
    if let Ok(e) = std::env::var("MAXERR") {
        cfg.solver.max_step_error = e.parse::<f64>().unwrap() * 1e-3;
    }
    if let Ok(h) = std::env::var("STEP") {
        cfg.solver.step_size = h.parse().unwrap();
    }
    for kv in &args[3..] {
        let (k, v) = kv.split_once('=').unwrap();
        *cfg.anatomy.field_mut(k).unwrap() = v.parse().unwrap();
    }
    let mut sim = Simulation::new(cfg).unwrap();
    let rest: Vec<Vec3> = sim.model().rest_positions().to_vec();
    let comm: f64 = std::env::var("COMM")
        .map(|v| v.parse().unwrap())
        .unwrap_or(0.005);
    let steps = (case.duration / comm).round() as usize;
    let mut v_prev: Vec<Vec3> = sim.model().velocities().to_vec();
    let mut worst_lte = (0.0f64, 0.0f64);
    for k in 0..steps {
        apply_inputs(&mut sim, &case, k as f64 * comm);
        if let Err(e) = sim.advance(grid_step(k, comm)) {
            println!("{e}");
            break;
        }
        let s = &sim;
        let k = k + 1;
        let v = s.model().velocities();
        let (mut lte, mut ln) = (0.0f64, 0);
        for (i, (a, b)) in v.iter().zip(&v_prev).enumerate() {
            let d = 0.5 * comm * (a - b).norm();
            if d > lte {
                (lte, ln) = (d, i);
            }
        }
        v_prev = v.to_vec();
        if lte > worst_lte.0 {
            worst_lte = (lte, k as f64 * comm);
        }
        print!("lte {:.3} mm node {ln:5} ", lte * 1e3);
        let x = s.model().positions();
        let (mut we, mut wj) = (0, f64::INFINITY);
        for (i, e) in s.model().elements().iter().enumerate() {
            let j = corner_j(&rest, x, e);
            if j < wj {
                (we, wj) = (i, j);
            }
        }
        let c: Vec3 = s.model().elements()[we]
            .iter()
            .map(|&n| rest[n])
            .sum::<Vec3>()
            / 8.0;
        println!(
            "t {:5.3} {} | worst corner J {:.3} el {} at rest ({:.1},{:.1},{:.1}) mm | its {} sub {}",
            k as f64 * comm,
            s.metrics(),
            wj,
            we,
            c.x * 1e3,
            c.y * 1e3,
            c.z * 1e3,
            s.last_stats().newton_iterations,
            s.last_stats().substeps
        );
        if let Ok(w) = std::env::var("NODE") {
            print_node(w.parse().unwrap(), &rest, x);
        }
        if let Ok(w) = std::env::var("WATCH") {
            for n in s.model().elements()[w.parse::<usize>().unwrap()] {
                print_node(n, &rest, x);
            }
        }
    }
    println!(
        "worst lte {:.3} mm at t {:.3}",
        worst_lte.0 * 1e3,
        worst_lte.1
    );
}

/// One node's rest position and displacement (mm).
fn print_node(n: usize, rest: &[Vec3], x: &[Vec3]) {
    let (r, d) = (rest[n] * 1e3, (x[n] - rest[n]) * 1e3);
    println!(
        "    node {n:5} rest ({:6.2},{:6.2},{:6.2}) disp ({:+6.2},{:+6.2},{:+6.2})",
        r.x, r.y, r.z, d.x, d.y, d.z
    );
}
