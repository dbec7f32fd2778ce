//! The benchmark cube of issue 2 (kept exactly so other solvers can be run on it).
//!
//! A 10 mm cube meshed n×n×n, the face x = 0 fixed in all directions; c10 = 2500 Pa,
//! c20 = 1175 Pa, others 0, κ = 1e5 Pa (quadratic U), ρ = 1040 kg/m³; static.
//! - Case P: the face x = 10 mm moved by −2 mm in x, its y and z free.
//! - Case M: no load, fibres along +x everywhere, activation ramped to 0.05 (σmax = 100 kPa),
//!   passive fibre term on (scaled by σmax).
//!
//! Reported: displacements (mm) of the nodes at (10, 10, 10) mm and (10, 5, 5) mm, the total
//! reaction force (N) on x = 0, the volume ratio v/V, the Newton iterations and wall times.

use super::model::{ElementMaterial, ElementMuscle, Model, ModelSpec, NodeConstraint};
use crate::Vec3;
use crate::config::{IntegrationMode, SolverSettings};
use crate::material::{MuscleMaterial, TissueMaterial, VolumetricLaw};
use crate::mesh::HexMesh;
use std::time::Instant;

/// Which load case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CubeCase {
    /// Prescribed −2 mm compression of the face x = 10 mm.
    P,
    /// Muscle activation 0.05 along +x.
    M,
}

/// Result of one benchmark run.
#[derive(Debug, Clone, PartialEq)]
pub struct CubeResult {
    /// Case.
    pub case: CubeCase,
    /// Elements per edge.
    pub n: usize,
    /// Displacement of the node at (10, 10, 10) mm, in mm.
    pub corner_mm: Vec3,
    /// Displacement of the node at (10, 5, 5) mm, in mm.
    pub face_centre_mm: Vec3,
    /// Total reaction force on the face x = 0 (N): the force the support exerts on the cube.
    pub reaction_n: Vec3,
    /// Current / reference volume.
    pub volume_ratio: f64,
    /// Newton iterations over all load steps.
    pub newton_iterations: usize,
    /// Load steps taken (and rejected).
    pub load_steps: usize,
    /// Rejected load steps.
    pub rejected: usize,
    /// Unknowns.
    pub dofs: usize,
    /// Wall time of model construction (pattern, symbolic factorisation), s.
    pub setup_s: f64,
    /// Wall time of the static solve, s.
    pub solve_s: f64,
    /// Mean time of one Newton iteration (assemble + factorise + solve), s.
    pub newton_iteration_s: f64,
    /// System evaluations (including line-search trials).
    pub assemblies: usize,
    /// Cumulative stage times: assemble, factorise, solve (s).
    pub stages_s: [f64; 3],
}

impl CubeResult {
    /// One-line JSON.
    pub fn to_json(&self) -> String {
        let v = |x: &Vec3| serde_json::json!([x.x, x.y, x.z]);
        serde_json::json!({
            "case": format!("{:?}", self.case),
            "n": self.n,
            "dofs": self.dofs,
            "node_10_10_10_displacement_mm": v(&self.corner_mm),
            "node_10_5_5_displacement_mm": v(&self.face_centre_mm),
            "reaction_force_x0_N": v(&self.reaction_n),
            "volume_ratio": self.volume_ratio,
            "newton_iterations": self.newton_iterations,
            "assemblies": self.assemblies,
            "load_steps": self.load_steps,
            "rejected_load_steps": self.rejected,
            "setup_s": self.setup_s,
            "wall_time_s": self.solve_s,
            "newton_iteration_s": self.newton_iteration_s,
            "assemble_s": self.stages_s[0],
            "factorize_s": self.stages_s[1],
            "linear_solve_s": self.stages_s[2],
        })
        .to_string()
    }
}

/// Number of load steps used for both cases.
pub const LOAD_STEPS: usize = 10;

/// Builds the benchmark model (exposed for tests).
pub fn build(case: CubeCase, n: usize) -> Result<Model, String> {
    build_with_bulk(case, n, 1e5)
}

/// The benchmark model with another bulk modulus κ (Pa), for incompressibility studies.
pub fn build_with_bulk(case: CubeCase, n: usize, bulk_modulus: f64) -> Result<Model, String> {
    if n == 0 {
        return Err("n must be >= 1".into());
    }
    let l = 0.01;
    let mesh = HexMesh::structured_box(Vec3::new(l, l, l), [n, n, n]);
    let tissue = TissueMaterial {
        c10: 2500.0,
        c01: 0.0,
        c11: 0.0,
        c20: 1175.0,
        c02: 0.0,
        bulk_modulus,
        volumetric: VolumetricLaw::Quadratic,
    };
    let muscle = match case {
        CubeCase::P => None,
        CubeCase::M => Some(ElementMuscle {
            law: MuscleMaterial {
                scale_passive_by_sigma_max: true,
                ..MuscleMaterial::default()
            },
            fibre: Vec3::new(1.0, 0.0, 0.0),
            activation_index: 0,
        }),
    };
    let mut spec = ModelSpec::new(mesh, ElementMaterial { tissue, muscle });
    spec.density = 1040.0;
    spec.n_activations = 1;
    spec.settings = SolverSettings {
        mode: IntegrationMode::FullNewton,
        tolerance: 1e-9,
        max_newton_iterations: 30,
        ..SolverSettings::default()
    };
    let tol = 1e-9;
    for (i, x) in spec.mesh.nodes.iter().enumerate() {
        if x.x.abs() < tol {
            spec.constraints[i] = NodeConstraint::Fixed;
        } else if case == CubeCase::P && (x.x - l).abs() < tol {
            spec.constraints[i] = NodeConstraint::Dirichlet([true, false, false]);
        }
    }
    Model::new(spec).map_err(|e| e.to_string())
}

fn find_node(m: &Model, p: Vec3) -> Option<usize> {
    m.rest_positions()
        .iter()
        .position(|x| (x - p).norm() < 1e-9)
}

/// Runs one case at resolution n (the benchmark's κ = 1e5 Pa).
pub fn run(case: CubeCase, n: usize) -> Result<CubeResult, String> {
    run_with_bulk(case, n, 1e5)
}

/// Runs one case with bulk modulus κ (Pa).
pub fn run_with_bulk(case: CubeCase, n: usize, bulk_modulus: f64) -> Result<CubeResult, String> {
    if n % 2 != 0 || n == 0 {
        return Err("n must be even so that a node sits at (10, 5, 5) mm".into());
    }
    // n × n × n elements: 32 is already 107k unknowns, and a large n would overflow the mesh's
    // allocation instead of being refused.
    if n > 32 {
        return Err(format!("n = {n} is larger than 32"));
    }
    let t0 = Instant::now();
    let mut model = build_with_bulk(case, n, bulk_modulus)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let l = 0.01;
    let moved: Vec<usize> = model
        .rest_positions()
        .iter()
        .enumerate()
        .filter(|(_, x)| (x.x - l).abs() < 1e-9)
        .map(|(i, _)| i)
        .collect();
    let fixed: Vec<usize> = model
        .rest_positions()
        .iter()
        .enumerate()
        .filter(|(_, x)| x.x.abs() < 1e-9)
        .map(|(i, _)| i)
        .collect();
    let rest = model.rest_positions().to_vec();
    let t1 = Instant::now();
    let report = model
        .solve_static(LOAD_STEPS, &mut |m: &mut Model, lam: f64| {
            match case {
                CubeCase::P => {
                    for &i in &moved {
                        m.set_prescribed_position(i, rest[i] - Vec3::new(0.002 * lam, 0.0, 0.0))?;
                    }
                }
                CubeCase::M => m.set_activation(0, 0.05 * lam)?,
            }
            Ok(())
        })
        .map_err(|e| e.to_string())?;
    let solve_s = t1.elapsed().as_secs_f64();
    let corner = find_node(&model, Vec3::new(l, l, l)).ok_or("no corner node")?;
    let centre = find_node(&model, Vec3::new(l, 0.5 * l, 0.5 * l)).ok_or("no centre node")?;
    let disp = |i: usize| (model.positions()[i] - rest[i]) * 1e3;
    let (v, v0) = model.volumes();
    let c = model.counters();
    Ok(CubeResult {
        case,
        n,
        corner_mm: disp(corner),
        face_centre_mm: disp(centre),
        reaction_n: model.reaction_force(&fixed),
        volume_ratio: v / v0,
        newton_iterations: report.newton_iterations,
        load_steps: report.steps,
        rejected: report.rejected,
        dofs: model.dofs(),
        setup_s,
        solve_s,
        newton_iteration_s: (c.assemble_s + c.factorize_s + c.solve_s)
            / report.newton_iterations.max(1) as f64,
        stages_s: [c.assemble_s, c.factorize_s, c.solve_s],
        assemblies: model.assemblies(),
    })
}

/// `lipjaw bench-cube --case P|M --n 4|8 [--json]`; returns the process exit code.
pub fn cli(args: &[String]) -> i32 {
    let mut case = None;
    let mut n = None;
    let mut json = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--case" => {
                case = match it.next().map(|s| s.as_str()) {
                    Some("P") | Some("p") => Some(CubeCase::P),
                    Some("M") | Some("m") => Some(CubeCase::M),
                    _ => None,
                }
            }
            "--n" => n = it.next().and_then(|s| s.parse::<usize>().ok()),
            "--json" => json = true,
            _ => {
                eprintln!("bench-cube: unknown argument {a}");
                return 2;
            }
        }
    }
    let (Some(case), Some(n)) = (case, n) else {
        eprintln!("usage: lipjaw bench-cube --case P|M --n 4|8 [--json]");
        return 2;
    };
    match run(case, n) {
        Ok(r) => {
            if json {
                println!("{}", r.to_json());
            } else {
                println!(
                    "cube case {:?} n={} dofs={}: u(10,10,10) = {:.4?} mm, u(10,5,5) = {:.4?} mm, \
                     reaction = {:.5?} N, v/V = {:.6}, Newton {} ({} load steps), wall {:.3} s, \
                     {:.2} ms per Newton iteration",
                    r.case,
                    r.n,
                    r.dofs,
                    r.corner_mm.as_slice(),
                    r.face_centre_mm.as_slice(),
                    r.reaction_n.as_slice(),
                    r.volume_ratio,
                    r.newton_iterations,
                    r.load_steps,
                    r.solve_s,
                    1e3 * r.newton_iteration_s
                );
            }
            0
        }
        Err(e) => {
            eprintln!("bench-cube failed: {e}");
            1
        }
    }
}
