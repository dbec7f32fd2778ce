//! The anatomy's promise, sampled: every anatomy within the parameters' ranges is either
//! refused with an error naming a parameter, or builds a face with no inverted or degenerate
//! element, no face node inside the teeth, no lip node inside the lower incisors and lips that
//! do not cross. Never a panic, and never the mesh-quality floor (an error naming no
//! parameter): that floor is a backstop, and the parameter checks should catch what it would.
//!
//! The samples: each parameter at its minimum and maximum alone, every pair of parameters at
//! their four extreme combinations, random anatomies (a fixed seed: uniform, and at the
//! corners of the ranges), and the anatomies that broke the mesh before the checks that now
//! refuse them, at mesh level 0 (the geometry map is the same at every level; level 1 is
//! checked on the singles and the known breakers).

use lipjaw::Vec3;
use lipjaw::anatomy::{ANATOMY_RANGES, AnatomyParams, OO_LOOP_EXPONENT_RANGE};
use lipjaw::config::MeshLevel;
use lipjaw::contact::TeethProfile;
use lipjaw::face::{FaceModel, build_face, build_face_part};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Every parameter a user may set, with its range.
fn ranges() -> Vec<(&'static str, f64, f64)> {
    let mut v: Vec<_> = ANATOMY_RANGES
        .iter()
        .map(|&(n, _, lo, hi)| (n, lo, hi))
        .collect();
    v.push((
        "ooLoopExponent",
        OO_LOOP_EXPONENT_RANGE.0,
        OO_LOOP_EXPONENT_RANGE.1,
    ));
    v.push(("ooLipLineRings", 0.0, 4.0));
    v.push(("restLensHoldRings", 0.0, 4.0));
    v
}

fn set(a: &mut AnatomyParams, name: &str, v: f64) {
    *a.field_mut(name).unwrap() = if name == "ooLipLineRings" {
        v.round()
    } else {
        v
    };
}

/// xorshift64: a fixed, dependency-free sequence in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// How far (m) the deepest of `nodes` lies inside `teeth`; 0 if none does.
fn deepest(x: &[Vec3], nodes: impl Iterator<Item = usize>, teeth: &TeethProfile) -> f64 {
    nodes.map(|n| -teeth.gap(&x[n]).0).fold(0.0, f64::max)
}

/// What is wrong with a built face, if anything.
fn defects(f: &FaceModel) -> Vec<String> {
    let mut out = Vec::new();
    let x = &f.mesh.nodes;
    if f.report.min_scaled_jacobian < lipjaw::face::MIN_SCALED_JACOBIAN {
        out.push(format!(
            "min scaled Jacobian {:.3}",
            f.report.min_scaled_jacobian
        ));
    }
    if x.iter()
        .any(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
    {
        out.push("non-finite node".into());
    }
    // 1 µm: the generator puts the deep surface on the teeth, up to round-off.
    let inside = deepest(x, 0..f.face_nodes, &f.teeth);
    let plate = deepest(
        x,
        f.deep_free_nodes.iter().copied().filter(|&n| x[n].y < 0.0),
        &f.lower_teeth,
    );
    for (depth, what) in [(inside, "a face node"), (plate, "a lower-lip node")] {
        if depth > 1e-6 {
            out.push(format!("{what} {:.3} mm inside the teeth", depth * 1e3));
        }
    }
    let cross = f
        .upper_margin_nodes
        .iter()
        .zip(&f.lower_margin_nodes)
        .map(|(&u, &l)| x[l].y - x[u].y)
        .fold(f64::NEG_INFINITY, f64::max);
    if cross > 1e-9 {
        out.push(format!("lips crossed by {:.3} mm", cross * 1e3));
    }
    out
}

/// Builds the full and the half face; the failures, described.
fn check(a: &AnatomyParams, level: MeshLevel) -> Vec<String> {
    let built = catch_unwind(AssertUnwindSafe(|| {
        (build_face(a, level), build_face_part(a, level, true))
    }));
    let Ok((full, half)) = built else {
        return vec!["panicked".into()];
    };
    let mut out = Vec::new();
    for (part, r) in [("full", full), ("half", half)] {
        match (r, a.validate()) {
            (Ok(f), Ok(())) => out.extend(defects(&f).into_iter().map(|d| format!("{part}: {d}"))),
            (Ok(_), Err(e)) => out.push(format!("{part}: built although validate says {e}")),
            (Err(e), _) if e.parameter.is_empty() => {
                out.push(format!("{part}: refused by the mesh floor only: {e}"))
            }
            (Err(_), _) => {}
        }
    }
    out
}

fn report(failures: &[(String, Vec<String>)]) {
    assert!(
        failures.is_empty(),
        "{} anatomies fail, e.g.:\n{}",
        failures.len(),
        failures
            .iter()
            .take(8)
            .map(|(a, d)| format!("  {a}: {}", d.join("; ")))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn each_parameter_at_its_extremes_builds_or_is_refused() {
    let mut failures = Vec::new();
    for (name, lo, hi) in ranges() {
        for v in [lo, hi] {
            let mut a = AnatomyParams::default();
            set(&mut a, name, v);
            // Level 2 too: two elements per layer there, so the deep elements are thinnest
            // (the lift off the teeth moves no node by more than a quarter of its deep element).
            for level in [MeshLevel::Coarse, MeshLevel::Default, MeshLevel::Fine] {
                let d = check(&a, level);
                if !d.is_empty() {
                    failures.push((format!("{name}={v} at {level:?}"), d));
                }
            }
        }
    }
    report(&failures);
}

#[test]
fn every_pair_of_extremes_builds_or_is_refused() {
    let r = ranges();
    let mut failures = Vec::new();
    let mut built = 0;
    for i in 0..r.len() {
        for j in i + 1..r.len() {
            for (vi, vj) in [
                (r[i].1, r[j].1),
                (r[i].1, r[j].2),
                (r[i].2, r[j].1),
                (r[i].2, r[j].2),
            ] {
                let mut a = AnatomyParams::default();
                set(&mut a, r[i].0, vi);
                set(&mut a, r[j].0, vj);
                built += usize::from(a.validate().is_ok());
                let d = check(&a, MeshLevel::Coarse);
                if !d.is_empty() {
                    failures.push((format!("{}={vi} {}={vj}", r[i].0, r[j].0), d));
                }
            }
        }
    }
    // Most pairs are valid anatomies: the sample tests the generator, not only the checks.
    assert!(built > 1000, "only {built} pairs accepted");
    report(&failures);
}

#[test]
fn random_anatomies_build_or_are_refused() {
    let r = ranges();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut failures = Vec::new();
    let mut built = 0;
    // The parameters that shape the upper face and the teeth together (the recession of the
    // labial face above the incisors, the patch above the lips, the incisors' overlap).
    const UPPER_FACE: [&str; 11] = [
        "upperAlveolarSetback",
        "upperLipHeight",
        "upperIncisorEdge",
        "faceTop",
        "ooRingBow",
        "restLipGap",
        "archRadius",
        "faceHalfWidth",
        "ooRingWidth",
        "overbite",
        "overjet",
    ];
    // Uniform in every range; the corners (each parameter at its minimum, its maximum or its
    // default), where the checks' cross-terms bite; and the corners of the upper face's
    // parameters alone.
    for (corner, only) in [(false, None), (true, None), (true, Some(&UPPER_FACE))] {
        for _ in 0..400 {
            let mut a = AnatomyParams::default();
            for &(name, lo, hi) in &r {
                if only.is_some_and(|o| !o.contains(&name)) {
                    continue;
                }
                let t = rng.next();
                let v = if !corner {
                    lo + t * (hi - lo)
                } else if t < 0.3 {
                    lo
                } else if t < 0.6 {
                    hi
                } else {
                    continue;
                };
                set(&mut a, name, v);
            }
            built += usize::from(a.validate().is_ok());
            let d = check(&a, MeshLevel::Coarse);
            if !d.is_empty() {
                let diff: Vec<String> = r
                    .iter()
                    .filter_map(|&(n, _, _)| {
                        let (mut x, mut y) = (a, AnatomyParams::default());
                        let (vx, vy) = (*x.field_mut(n).unwrap(), *y.field_mut(n).unwrap());
                        (vx != vy).then(|| format!("{n}={vx}"))
                    })
                    .collect();
                failures.push((diff.join(" "), d));
            }
        }
    }
    assert!(built > 200, "only {built} random anatomies accepted");
    report(&failures);
}

/// Anatomies that once built broken meshes (found by sampling in session 14), each refused now
/// by a check that names the parameter.
#[test]
fn the_known_breakers_are_refused_by_name() {
    let cases: [(&[(&str, f64)], &str); 3] = [
        // The upper face receded behind the arch axis at the top rim: 56 inverted elements at
        // level 0 (setback 10), or inverted corners with positive Gauss-point determinants,
        // so that the run went through (setback 8).
        (
            &[
                ("archRadius", 35.0),
                ("faceHalfWidth", 54.0),
                ("ooRingWidth", 2.5),
                ("faceTop", 40.0),
                ("upperLipHeight", 12.0),
                ("upperIncisorEdge", 2.0),
                ("upperAlveolarSetback", 8.0),
            ],
            "upperAlveolarSetback",
        ),
        (
            &[
                ("archRadius", 50.0),
                ("faceTop", 40.0),
                ("upperLipHeight", 12.0),
                ("upperIncisorEdge", 2.0),
                ("upperAlveolarSetback", 10.0),
                ("ooRingBow", 10.0),
            ],
            "upperAlveolarSetback",
        ),
        // The upper incisors' face receded behind the lower incisors over the overbite: the
        // lower lip started 0.34 mm inside the lower incisors in the jaw scenes.
        (
            &[
                ("upperIncisorEdge", -6.0),
                ("overbite", 6.0),
                ("overjet", 1.0),
                ("marginTeethGap", 0.0),
                ("upperAlveolarSetback", 10.0),
            ],
            "upperAlveolarSetback",
        ),
    ];
    for (values, parameter) in cases {
        let mut a = AnatomyParams::default();
        for &(n, v) in values {
            set(&mut a, n, v);
        }
        let e = a.validate().expect_err("refused");
        assert_eq!(e.parameter, parameter, "{values:?}: {e}");
        for level in [MeshLevel::Coarse, MeshLevel::Default] {
            assert_eq!(build_face(&a, level).unwrap_err().parameter, parameter);
        }
    }
}
