//! The `lipjaw` command line: reproduce the paper's experiments, run one case, report meshes,
//! run the benchmark cube.

use lipjaw::anatomy::AnatomyParams;
use lipjaw::config::{MeshLevel, SimulationConfig};
use lipjaw::paper::{METRICS, reference_values};
use lipjaw::runner::{COMMUNICATION_STEP, CaseResult, run_case};
use lipjaw::scene::experiment;
use std::process::ExitCode;

const USAGE: &str = "usage:
  lipjaw reproduce --experiment 1|2|3 [--level 0..3] [--case NAME] [--json]
                   [--opener-levels A,B,C] (experiment 3)
                   [--full-newton|--linearly-implicit] [--step-ms X] [--tolerance X] [--bulk-modulus PA]
                   [--sigma-max PA]
                   [--force-length] [--passive-unscaled] [--damping-positive-part]
                   [--jaw-force-velocity] [--jaw-gravity M_S2]
                   [--half-model|--full-model]
                   [--comm-ms X] [--max-penetration-mm X] [--max-penetration-increase-mm X]
                   [--max-volume-change X] [--max-step-error-mm X] [--reuse-iterations N]
                   [--reuse-tolerance X] [--contact-iterations N] [--contact-augmentations N] [--volume-augmentations N]
                   [--volume-tolerance X] [--max-substep-depth N]
                   [--anatomy name=value]...
  lipjaw run --experiment N --case NAME [--level L] [--vtu DIR] [reproduce's solver flags]
             [--anatomy name=value]...
  lipjaw calibrate-jaw [--level L] [reproduce's solver flags] [--anatomy name=value]...
  lipjaw outline --experiment N --case NAME [--level L] [reproduce's solver flags]
                 [--anatomy name=value]...
  lipjaw ring-mechanics --experiment N --case NAME [--level L] [--anatomy name=value]...
  lipjaw mesh [--level L] [--anatomy name=value]...
  lipjaw bench-cube --case P|M --n 4|8 [--json]";

fn flag<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|s| s.as_str())
}

/// The value of `name` parsed as `T`, or `None` when the flag is absent; a value that does not
/// parse is an error naming the flag.
fn parsed<T: std::str::FromStr>(args: &[String], name: &str) -> Result<Option<T>, String>
where
    T::Err: std::fmt::Display,
{
    flag(args, name)
        .map(|s| s.parse::<T>().map_err(|e| format!("{name}: {e}")))
        .transpose()
}

fn level_of(args: &[String]) -> Result<MeshLevel, String> {
    match flag(args, "--level") {
        None => Ok(MeshLevel::Default),
        Some(s) => s
            .parse::<i64>()
            .ok()
            .and_then(MeshLevel::from_index)
            .ok_or_else(|| {
                format!("unknown mesh level {s:?} (0 coarse, 1 default, 2 fine, 3 reference)")
            }),
    }
}

fn values(m: &lipjaw::metrics::LipMetrics) -> [f64; 5] {
    [
        m.upper_protrusion_mm,
        m.lower_protrusion_mm,
        m.opening_width_mm,
        m.opening_height_mm,
        m.opening_area_mm2,
    ]
}

fn case_json(n: u32, r: &CaseResult) -> serde_json::Value {
    let v = values(&r.metrics);
    let mut o = serde_json::json!({ "name": r.name });
    match n {
        1 => {
            o["layer"] = r.name[0..1].into();
            o["ring"] = r.name[1..].parse::<u64>().unwrap_or(0).into();
        }
        2 => {
            let (u, l) = r.name[1..].split_once('L').unwrap_or(("0", "0"));
            o["upper_ring"] = u.parse::<u64>().unwrap_or(0).into();
            o["lower_ring"] = l.parse::<u64>().unwrap_or(0).into();
        }
        _ => {
            o["jaw_opening"] = r.metrics.jaw_opening_mm.into();
            o["incisor_protrusion"] = r.metrics.jaw_incisor_protrusion_mm.into();
            o["incisor_height"] = r.metrics.jaw_incisor_height_mm.into();
        }
    }
    for (k, m) in METRICS.iter().enumerate() {
        o[*m] = v[k].into();
    }
    o["closed"] = r.metrics.closed.into();
    o["corner_forward"] = r.metrics.corner_forward_mm.into();
    o["corner_up"] = r.metrics.corner_up_mm.into();
    o["corner_lateral"] = r.metrics.corner_lateral_mm.into();
    o["wall_s"] = r.wall_s.into();
    o["newton_iterations"] = r.newton_iterations.into();
    o["substeps"] = r.substeps.into();
    o["substeps_by_cause"] = lipjaw::fem::RejectionCause::nonzero(&r.substeps_by_cause)
        .map(|(c, n)| (c.name().to_string(), serde_json::Value::from(n)))
        .collect::<serde_json::Map<_, _>>()
        .into();
    o["max_volume_change"] = r.max_volume_change.into();
    o["max_penetration_mm"] = r.max_penetration_mm.into();
    o["final_penetration_mm"] = r.final_penetration_mm.into();
    o["max_overlap_lips_mm"] = r.max_overlap.lip_lip_mm.into();
    o["max_overlap_teeth_mm"] = r.max_overlap.lip_teeth_mm.into();
    o["max_overlap_teeth_beyond_rest_mm"] = r.max_overlap.lip_teeth_beyond_rest_mm.into();
    o["max_step_error_mm"] = r.max_step_error_mm.into();
    let c = &r.counters;
    o["stages_s"] = serde_json::json!({
        "assemble": c.assemble_s, "factorize": c.factorize_s, "solve": c.solve_s,
        "contact": c.contact_s, "metrics": c.metrics_s,
    });
    o["dofs"] = c.dofs.into();
    o["factorizations"] = c.factorizations.into();
    o["reused_solves"] = c.reused_solves.into();
    o["reuse_iterations"] = c.reuse_iterations.into();
    o
}

/// `--full-newton`, `--linearly-implicit`, `--step-ms X`, `--tolerance X`,
/// `--max-penetration-mm X`, `--max-penetration-increase-mm X`, `--max-volume-change X`,
/// `--max-step-error-mm X`, `--reuse-iterations N`, `--reuse-tolerance X`,
/// `--contact-iterations N`, `--contact-augmentations N`, `--volume-augmentations N`, `--volume-tolerance X`, `--max-substep-depth N`,
/// `--anatomy name=value`, `--bulk-modulus X`, `--sigma-max X`, `--force-length`, `--passive-unscaled`,
/// `--damping-positive-part`, `--jaw-force-velocity`, `--jaw-gravity X` (m/s²), `--half-model`
/// (the symmetry-plane half model), `--full-model`.
fn solver_flags(args: &[String], cfg: &mut SimulationConfig) -> Result<(), String> {
    use lipjaw::config::IntegrationMode;
    if args.iter().any(|a| a == "--full-newton") {
        cfg.solver.mode = IntegrationMode::FullNewton;
    }
    if args.iter().any(|a| a == "--half-model") {
        cfg.half_model = true;
    }
    if args.iter().any(|a| a == "--full-model") {
        cfg.half_model = false;
    }
    if args.iter().any(|a| a == "--linearly-implicit") {
        cfg.solver.mode = IntegrationMode::LinearlyImplicit;
    }
    let sol = &mut cfg.solver;
    if let Some(ms) = parsed::<f64>(args, "--step-ms")? {
        sol.step_size = ms * 1e-3;
    }
    if let Some(mm) = parsed::<f64>(args, "--max-penetration-mm")? {
        sol.max_penetration = mm * 1e-3;
    }
    if let Some(mm) = parsed::<f64>(args, "--max-penetration-increase-mm")? {
        sol.max_penetration_increase = mm * 1e-3;
    }
    sol.max_volume_change = parsed(args, "--max-volume-change")?.unwrap_or(sol.max_volume_change);
    if let Some(mm) = parsed::<f64>(args, "--max-step-error-mm")? {
        sol.max_step_error = mm * 1e-3;
    }
    sol.reuse_iterations = parsed(args, "--reuse-iterations")?.unwrap_or(sol.reuse_iterations);
    sol.reuse_tolerance = parsed(args, "--reuse-tolerance")?.unwrap_or(sol.reuse_tolerance);
    sol.contact_iterations =
        parsed(args, "--contact-iterations")?.unwrap_or(sol.contact_iterations);
    sol.contact_augmentations =
        parsed(args, "--contact-augmentations")?.unwrap_or(sol.contact_augmentations);
    sol.volume_augmentations =
        parsed(args, "--volume-augmentations")?.unwrap_or(sol.volume_augmentations);
    sol.volume_tolerance = parsed(args, "--volume-tolerance")?.unwrap_or(sol.volume_tolerance);
    sol.tolerance = parsed(args, "--tolerance")?.unwrap_or(sol.tolerance);
    sol.max_substep_depth = parsed(args, "--max-substep-depth")?.unwrap_or(sol.max_substep_depth);
    anatomy_flags(args, &mut cfg.anatomy)?;
    if args.iter().any(|a| a == "--force-length") {
        cfg.materials.muscle.force_length = true;
    }
    if args.iter().any(|a| a == "--passive-unscaled") {
        cfg.materials.muscle.scale_passive_by_sigma_max = false;
    }
    if args.iter().any(|a| a == "--damping-positive-part") {
        cfg.materials.damping_positive_part = true;
    }
    let muscle = &mut cfg.materials.muscle;
    muscle.sigma_max = parsed(args, "--sigma-max")?.unwrap_or(muscle.sigma_max);
    let tissue = &mut cfg.materials.tissue;
    tissue.bulk_modulus = parsed(args, "--bulk-modulus")?.unwrap_or(tissue.bulk_modulus);
    if args.iter().any(|a| a == "--jaw-force-velocity") {
        cfg.jaw.hill.force_velocity = true;
    }
    cfg.jaw.gravity_m_s2 = parsed(args, "--jaw-gravity")?.unwrap_or(cfg.jaw.gravity_m_s2);
    Ok(())
}

/// `--anatomy name=value` (names as in the FMU, e.g. restLipGap=3), repeatable.
fn anatomy_flags(args: &[String], anatomy: &mut AnatomyParams) -> Result<(), String> {
    for (i, a) in args.iter().enumerate() {
        if a != "--anatomy" {
            continue;
        }
        let kv = args.get(i + 1).ok_or("--anatomy needs name=value")?;
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--anatomy {kv}: expected name=value"))?;
        let v: f64 = v.parse().map_err(|e| format!("--anatomy {kv}: {e}"))?;
        set_anatomy(anatomy, k, v)?;
    }
    Ok(())
}

/// `--comm-ms X`: the communication step (ms) at which inputs are set and metrics sampled, as an
/// FMI importer would; the default is the FMU's DefaultExperiment step. Internal steps never
/// cross a communication point, so `--step-ms` larger than this has no effect without it.
fn comm_step_of(args: &[String]) -> Result<f64, String> {
    match parsed::<f64>(args, "--comm-ms")? {
        None => Ok(COMMUNICATION_STEP),
        Some(ms) if ms.is_finite() && ms > 0.0 => Ok(ms * 1e-3),
        Some(ms) => Err(format!("--comm-ms: {ms} is not a positive time")),
    }
}

fn set_anatomy(a: &mut AnatomyParams, name: &str, v: f64) -> Result<(), String> {
    *a.field_mut(name)
        .ok_or_else(|| format!("unknown anatomy parameter {name:?}"))? = v;
    Ok(())
}

/// `--opener-levels A,B,C`: experiment 3's opener activations (the paper ramp's level) for its
/// three cases in order, instead of [`lipjaw::scene::EXPERIMENT3_OPENER_LEVELS`], e.g. those
/// `lipjaw calibrate-jaw` finds for another model variant. The case names stay.
fn opener_levels(n: u32, list: &str, cases: &mut [lipjaw::scene::Case]) -> Result<(), String> {
    use lipjaw::scene::Profile;
    if n != 3 {
        return Err("--opener-levels: only experiment 3 drives the jaw".into());
    }
    let levels = list
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("--opener-levels {list}: {e}"))?;
    if levels.len() != cases.len() || levels.iter().any(|a| !(0.0..=1.0).contains(a)) {
        return Err(format!(
            "--opener-levels {list}: expected {} activations in [0, 1]",
            cases.len()
        ));
    }
    for (c, a) in cases.iter_mut().zip(levels) {
        for (_, p) in &mut c.jaw_muscles {
            *p = Profile::paper_ramp(a);
        }
    }
    Ok(())
}

fn reproduce(args: &[String]) -> Result<(), String> {
    let n: u32 = flag(args, "--experiment")
        .and_then(|s| s.parse().ok())
        .ok_or("--experiment 1|2|3 is required")?;
    let mut cases = experiment(n).ok_or_else(|| format!("no experiment {n}"))?;
    if let Some(list) = flag(args, "--opener-levels") {
        opener_levels(n, list, &mut cases)?;
    }
    let level = level_of(args)?;
    let json = args.iter().any(|a| a == "--json");
    let mut base = SimulationConfig {
        level,
        ..Default::default()
    };
    solver_flags(args, &mut base)?;
    let only = flag(args, "--case");
    let comm_step = comm_step_of(args)?;
    let mut results = Vec::new();
    for c in cases.iter().filter(|c| only.is_none_or(|o| o == c.name)) {
        let steps = c.duration / comm_step;
        if (steps - steps.round()).abs() > 1e-9 * steps.max(1.0) || steps.round() < 1.0 {
            return Err(format!(
                "--comm-ms: {} ms does not divide case {}'s {} ms",
                comm_step * 1e3,
                c.name,
                c.duration * 1e3
            ));
        }
        if !json {
            eprintln!("running {} …", c.name);
        }
        let r = run_case(&base, c, comm_step).map_err(|e| format!("case {}: {e}", c.name))?;
        results.push(r);
    }
    let named: Vec<(String, lipjaw::metrics::LipMetrics)> = results
        .iter()
        .map(|r| (r.name.clone(), r.metrics))
        .collect();
    // Experiment 2's comparison with single layers needs experiment 1 and is left out here.
    let findings = match n {
        1 => lipjaw::findings::experiment1(&named),
        2 => lipjaw::findings::experiment2(&named, &[]),
        _ => lipjaw::findings::experiment3(&named),
    };
    if json {
        let out = serde_json::json!({
            "experiment": n,
            "level": level as i64,
            "cases": results.iter().map(|r| case_json(n, r)).collect::<Vec<_>>(),
            "findings": findings
                .iter()
                .map(|f| serde_json::json!({"id": f.id, "holds": f.holds, "detail": f.detail}))
                .collect::<Vec<_>>(),
        });
        println!("{out}");
        return Ok(());
    }
    println!("Experiment {n}, mesh level {level:?}: ours | paper | error (ours − paper)");
    print!("{:<6}", "case");
    for m in METRICS {
        print!(" | {m:>20}");
    }
    if n == 3 {
        print!(" | {:>8}", "jaw mm");
    }
    println!(" | {:>7}", "wall s");
    let mut sq = [0.0; 5];
    for r in &results {
        let ours = values(&r.metrics);
        let paper = reference_values(n, &r.name).unwrap_or([f64::NAN; 5]);
        print!("{:<6}", r.name);
        for k in 0..5 {
            let e = ours[k] - paper[k];
            sq[k] += e * e;
            print!(" | {:>6.1} {:>6.1} {:>+6.1}", ours[k], paper[k], e);
        }
        if n == 3 {
            print!(" | {:>8.1}", r.metrics.jaw_opening_mm);
        }
        println!(" | {:>7.2}", r.wall_s);
    }
    print!("{:<6}", "RMS");
    for s in sq {
        print!(" | {:>20.2}", (s / results.len() as f64).sqrt());
    }
    println!();
    println!("Findings:");
    for f in findings {
        println!(
            "  [{}] {}: {} ({})",
            if f.holds { "holds" } else { "FAILS" },
            f.id,
            f.statement,
            f.detail
        );
    }
    Ok(())
}

/// Finds the opener activation (anterior digastric and inferior lateral pterygoid together) that
/// opens the jaw by each target with the face attached and the experiment-3 OO activation, by
/// bisection on the activation (the opening grows monotonically with it).
fn calibrate_jaw(args: &[String]) -> Result<(), String> {
    let level = level_of(args)?;
    let mut base = SimulationConfig {
        level,
        ..Default::default()
    };
    solver_flags(args, &mut base)?;
    let template = experiment(3).ok_or("no experiment 3")?.remove(0);
    let opening = |a: f64| -> Result<f64, String> {
        let mut case = template.clone();
        for (_, p) in case.jaw_muscles.iter_mut() {
            *p = lipjaw::scene::Profile::paper_ramp(a);
        }
        let r = run_case(&base, &case, COMMUNICATION_STEP).map_err(|e| e.to_string())?;
        eprintln!(
            "  activation {a:.4} → jaw opening {:.2} mm",
            r.metrics.jaw_opening_mm
        );
        Ok(r.metrics.jaw_opening_mm)
    };
    let rest = opening(0.0)?;
    println!(
        "opener activation 0: jaw opening {rest:.2} mm (gravity against the face and occlusal stops)"
    );
    for target in [10.0, 16.0, 21.0] {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            let o = opening(mid)?;
            if (o - target).abs() < best.0 {
                best = ((o - target).abs(), mid, o);
            }
            if (o - target).abs() < 0.25 {
                break;
            }
            if o < target { lo = mid } else { hi = mid }
        }
        println!(
            "target {target:.0} mm: opener activation {:.4} gives {:.2} mm",
            best.1, best.2
        );
    }
    Ok(())
}

/// The case named by `--experiment N --case NAME` and its configuration (level, solver and
/// anatomy flags applied).
fn one_case(args: &[String]) -> Result<(lipjaw::scene::Case, SimulationConfig), String> {
    let n: u32 = flag(args, "--experiment")
        .and_then(|s| s.parse().ok())
        .ok_or("--experiment N is required")?;
    let name = flag(args, "--case").ok_or("--case NAME is required")?;
    experiment(n).ok_or_else(|| format!("no experiment {n}"))?;
    let case =
        lipjaw::scene::case(n, name).ok_or_else(|| format!("no case {name} in experiment {n}"))?;
    let mut cfg = SimulationConfig {
        level: level_of(args)?,
        scene: case.scene,
        ..Default::default()
    };
    solver_flags(args, &mut cfg)?;
    Ok((case, cfg))
}

/// Runs one case; optionally writes the face at rest and every 50 ms as `.vtu` for ParaView.
fn run(args: &[String]) -> Result<(), String> {
    use lipjaw::runner::drive_case;
    use lipjaw::simulation::Simulation;
    let (case, cfg) = one_case(args)?;
    let name = case.name.as_str();
    let vtu = flag(args, "--vtu").map(std::path::PathBuf::from);
    if let Some(d) = &vtu {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let mut sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
    let write = |sim: &Simulation, k: usize| -> Result<(), String> {
        let Some(d) = &vtu else { return Ok(()) };
        let f = sim.face();
        let x = &sim.positions()[..f.face_nodes];
        let disp: Vec<lipjaw::Vec3> = x.iter().zip(&f.mesh.nodes).map(|(a, b)| a - b).collect();
        let act: Vec<f64> = f
            .element_oo
            .iter()
            .map(|s| s.map_or(0.0, |s| sim.oo_activation(s)))
            .collect();
        let ring: Vec<f64> = f
            .element_oo
            .iter()
            .map(|s| s.map_or(0.0, |s| s.ring as f64))
            .collect();
        let path = d.join(format!("{name}_{k:04}.vtu"));
        lipjaw::mesh::write_vtu(
            &path,
            x,
            &f.mesh.elements,
            &[("displacement", &disp)],
            &[("activation", &act), ("oo_ring", &ring)],
        )
        .map_err(|e| format!("{}: {e}", path.display()))
    };
    write(&sim, 0)?;
    drive_case(&mut sim, &case, |sim, k| {
        if k % 10 == 0 { write(sim, k) } else { Ok(()) }
    })?;
    println!("{name}: {}", sim.metrics());
    Ok(())
}

/// The lip outlines of one case at rest and at the end, as JSON: the frontal outline of the lip
/// margins (per margin column, the lowest point of the upper lip and the highest of the lower lip
/// in the frontal projection) and the midsagittal skin profile (z, y), in mm. Same runner as the
/// FMU, so the outlines belong to the FMU's results.
fn outline(args: &[String]) -> Result<(), String> {
    use lipjaw::runner::drive_case;
    use lipjaw::simulation::Simulation;
    let (case, cfg) = one_case(args)?;
    let name = case.name.as_str();
    let mut sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
    let snapshot = |sim: &Simulation| -> serde_json::Value {
        let f = sim.face();
        let x = sim.positions();
        let mut cols: std::collections::BTreeMap<i64, (f64, f64, f64)> = Default::default();
        for (&u, &l) in f.upper_margin_nodes.iter().zip(&f.lower_margin_nodes) {
            // Margin columns share their angle about the arch axis through every depth.
            let r = f.teeth.arch_radius;
            let p = f.mesh.nodes[u];
            let key = (p.x.atan2(p.z + r) * 1e6).round() as i64;
            let e = cols
                .entry(key)
                .or_insert((0.0, f64::INFINITY, f64::NEG_INFINITY));
            e.0 = if e.1.is_finite() {
                e.0
            } else {
                0.5 * (x[u].x + x[l].x) * 1e3
            };
            e.1 = e.1.min(x[u].y * 1e3);
            e.2 = e.2.max(x[l].y * 1e3);
        }
        if sim.config().half_model {
            // The half model's columns (x ≥ 0) and their mirror images.
            let mirror: Vec<(i64, (f64, f64, f64))> = cols
                .iter()
                .filter(|&(&k, _)| k > 0)
                .map(|(&k, &(a, b, c))| (-k, (-a, b, c)))
                .collect();
            cols.extend(mirror);
        }
        let frontal: Vec<[f64; 3]> = cols.values().map(|&(a, b, c)| [a, b, c]).collect();
        let profile: Vec<[f64; 2]> = f
            .midline_skin
            .iter()
            .map(|&i| [x[i].z * 1e3, x[i].y * 1e3])
            .collect();
        serde_json::json!({ "frontal_x_upper_lower": frontal, "profile_z_y": profile })
    };
    let rest = snapshot(&sim);
    drive_case(&mut sim, &case, |_, _| Ok(()))?;
    println!(
        "{}",
        serde_json::json!({ "case": name, "rest": rest, "end": snapshot(&sim) })
    );
    Ok(())
}

/// How an activated OO ring loads the face at the end of a case, as JSON (lengths in mm, forces
/// in mN): per active OO element its rest centre and its fibre stretch |F a0| and volume ratio
/// J at the element centre (where the ring shortens), and, on the half model (the default), the
/// x-force the midsagittal symmetry plane exerts on the half face per midline node row, summed
/// through the depth (negative: tension across the midline, positive: compression), by rest
/// height. The rows show how the ring's tension crossing the midline is balanced within the
/// lip: tension in the ring's rows against compression in the rows above or below it is an
/// in-plane bending couple, which bends the lip towards the opening when the ring lies on the
/// lip's far side of the compressed rows (peripheral rings) and away from it when the ring is
/// at the margin (measured: S1 at level 1 carries −0.43 N across the midline in its two node
/// rows against +0.23 N in the rows above; S4 −0.58 N at 8.5–17.5 mm against +0.13 N below).
/// The plane force is the residual of the last assembly, i.e. taken at the start of the last
/// step (t = 495 ms) and including the small inertia of that step; on midline nodes that are
/// also clamped (skull or mandible) it includes the clamp's reaction.
fn ring_mechanics(args: &[String]) -> Result<(), String> {
    use lipjaw::runner::drive_case;
    use lipjaw::simulation::Simulation;
    let (case, cfg) = one_case(args)?;
    let mut sim = Simulation::new(cfg).map_err(|e| e.to_string())?;
    drive_case(&mut sim, &case, |_, _| Ok(()))?;
    let f = sim.face();
    let x = sim.positions();
    let x0 = &f.mesh.nodes;
    let grad = lipjaw::fem::hex8::shape_gradients(&[0.0; 3]);
    let mut elements = Vec::new();
    for (e, nodes) in f.mesh.elements.iter().enumerate() {
        let Some(set) = f.element_oo[e] else { continue };
        if !case.oo_sets.contains(&set) {
            continue;
        }
        let (mut j0, mut j1) = (lipjaw::Mat3::zeros(), lipjaw::Mat3::zeros());
        let mut c = lipjaw::Vec3::zeros();
        for (a, &n) in nodes.iter().enumerate() {
            for d in 0..3 {
                for r in 0..3 {
                    j0[(r, d)] += x0[n][r] * grad[a][d];
                    j1[(r, d)] += x[n][r] * grad[a][d];
                }
            }
            c += x0[n] / 8.0;
        }
        let inv = j0.try_inverse().ok_or("degenerate rest element")?;
        let def = j1 * inv;
        elements.push(serde_json::json!({
            "set": set.to_string(),
            "rest_centre": [c.x * 1e3, c.y * 1e3, c.z * 1e3],
            "fibre_stretch": (def * f.fibre[e]).norm(),
            "J": def.determinant(),
        }));
    }
    let mut rows: std::collections::BTreeMap<i64, Vec<usize>> = Default::default();
    if sim.config().half_model {
        for (n, p) in x0.iter().enumerate().take(f.face_nodes) {
            if p.x == 0.0 {
                rows.entry((p.y * 1e5).round() as i64).or_default().push(n);
            }
        }
    }
    let midline: Vec<[f64; 2]> = rows
        .iter()
        .map(|(&y, ns)| [y as f64 * 1e-2, sim.model().reaction_force(ns).x * 1e3])
        .collect();
    let m = sim.metrics();
    println!(
        "{}",
        serde_json::json!({
            "case": case.name,
            "metrics": {"Pu": m.upper_protrusion_mm, "Pl": m.lower_protrusion_mm,
                "W": m.opening_width_mm, "H": m.opening_height_mm, "A": m.opening_area_mm2},
            "elements": elements,
            "midline_rest_y_mm_x_force_mN": midline,
        })
    );
    Ok(())
}

fn mesh(args: &[String]) -> Result<(), String> {
    let levels = match flag(args, "--level") {
        Some(_) => vec![level_of(args)?],
        None => MeshLevel::ALL.to_vec(),
    };
    let mut anatomy = AnatomyParams::default();
    anatomy_flags(args, &mut anatomy)?;
    anatomy.validate().map_err(|e| e.to_string())?;
    println!(
        "level | elements | nodes | min scaled Jacobian | median edge (mm) | deep nodes lifted off the teeth (largest lift, mm)"
    );
    for l in levels {
        let f = lipjaw::face::build_face(&anatomy, l).map_err(|e| e.to_string())?;
        let r = f.report;
        println!(
            "{l:?} | {} | {} | {:.3} | {:.2} | {} ({:.3})",
            r.elements,
            r.nodes,
            r.min_scaled_jacobian,
            r.median_edge_mm,
            r.lifted_nodes,
            r.max_lift_mm
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let res = match args.get(1).map(|s| s.as_str()) {
        Some("reproduce") => reproduce(&args[2..]),
        Some("mesh") => mesh(&args[2..]),
        Some("run") => run(&args[2..]),
        Some("outline") => outline(&args[2..]),
        Some("ring-mechanics") => ring_mechanics(&args[2..]),
        Some("calibrate-jaw") => calibrate_jaw(&args[2..]),
        Some("bench-cube") => {
            return match lipjaw::fem::bench_cube::cli(&args[2..]) {
                0 => ExitCode::SUCCESS,
                c => ExitCode::from(c.clamp(1, 255) as u8),
            };
        }
        _ => Err(USAGE.to_string()),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lipjaw: {e}");
            ExitCode::from(2)
        }
    }
}
