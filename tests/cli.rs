//! The `lipjaw` command line: solver options reach the simulation, bad values are refused by name.

use std::process::Command;

fn lipjaw(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lipjaw"))
        .args(args)
        .output()
        .expect("run lipjaw")
}

/// One case of `lipjaw reproduce --json` as a JSON value.
fn one_case(args: &[&str]) -> serde_json::Value {
    let out = lipjaw(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    v["cases"][0].clone()
}

/// `lipjaw reproduce --experiment 3 --case jaw16 --json` with `extra` options.
fn jaw16<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "reproduce",
        "--experiment",
        "3",
        "--case",
        "jaw16",
        "--json",
    ];
    v.extend_from_slice(extra);
    v
}

#[test]
fn contact_iterations_augmentations_and_step_options_reach_the_solver() {
    let base = jaw16(&["--level", "0", "--step-ms", "50", "--comm-ms", "50"]);
    let default = one_case(&base);
    let mut plain = base.clone();
    plain.extend(["--contact-iterations", "0"]);
    let mut with_pass = plain.clone();
    with_pass.extend(["--contact-augmentations", "1"]);
    let (plain, aug) = (one_case(&plain), one_case(&with_pass));
    let solves = |c: &serde_json::Value| c["factorizations"].as_u64().unwrap();
    let (p, i, a) = (solves(&plain), solves(&default), solves(&aug));
    // 50 ms steps: plain rejection halves some of them where the lips slide over the incisal
    // crest and meet the moving lower teeth; the default contact iteration, or one multiplier
    // pass, carries more of them. Measured in session 19 (the teeth contact's slave lattice):
    // 54 solves plain, 44 with the iteration, 45 with the pass; session 20 (per-direction
    // lattice, edge row off the edge by the arch's sag): 56 / 48 / 49. Until session 19 the
    // scenario was 20 ms steps (session 12: 101 / 53 / 48), which no longer halve at all (29
    // solves each).
    assert!(i < p, "{i} factorisations with the iteration, {p} without");
    assert!(a < p, "{a} factorisations with the pass, {p} without");
    assert!(
        a.min(i) >= 10,
        "{a}, {i}: fewer solves than 50 ms steps in 500 ms"
    );
}

#[test]
fn the_local_error_control_carries_steps_that_fail_without() {
    // Measured in session 20: jaw16 at the coarse level with 100 ms steps. With the local error
    // control off, a step is accepted with its error unchecked and a later one runs the lips
    // into the teeth faster than halving resolves: refused with the contact iteration (the
    // lower teeth, 0 -> 0.178 mm in one step, solver.maxPenetrationIncrease), without it (the
    // upper teeth, 0 -> 0.190 mm) and without it at depth 12 (0.080 -> 0.180 mm). With the
    // default control the inaccurate steps are halved and the run takes 86 solves. (Session 19
    // used 50 ms steps, which since session 20's finer deep faces at rest and per-direction
    // slave lattice complete without the control too, in 24 / 52 / 52 solves; sessions 9-18
    // jaw16 at 10 ms with the deep attachments' edges at 21 / 21 mm.)
    let base = jaw16(&["--level", "0", "--step-ms", "100", "--comm-ms", "100"]);
    let mut off = base.clone();
    off.extend(["--max-step-error-mm", "inf"]);
    let mut plain_off = off.clone();
    plain_off.extend(["--contact-iterations", "0"]);
    let mut deeper = plain_off.clone();
    deeper.extend(["--max-substep-depth", "12"]);
    for args in [&off, &plain_off, &deeper] {
        let out = lipjaw(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("maxPenetration"),
            "{args:?}: the scenario no longer fails without the error control: {err}"
        );
    }
    let controlled = one_case(&base);
    let jaw = controlled["jaw_opening"].as_f64().unwrap();
    assert!((jaw - 16.0).abs() < 0.5, "jaw opening {jaw} mm");
    let solves = controlled["newton_iterations"].as_u64().unwrap();
    assert!(solves < 120, "{solves} solves with the error control");
    let worst = controlled["max_step_error_mm"].as_f64().unwrap();
    assert!(worst <= 0.5, "accepted local error estimate {worst} mm");
}

#[test]
fn a_bad_option_value_is_refused_by_name() {
    for (flag, value) in [
        ("--contact-augmentations", "one"),
        ("--contact-iterations", "-2"),
        ("--step-ms", "fast"),
        ("--reuse-iterations", "-1"),
        ("--max-substep-depth", "deep"),
    ] {
        let out = lipjaw(&[
            "reproduce",
            "--experiment",
            "2",
            "--level",
            "0",
            flag,
            value,
        ]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{flag} {value}: {err}");
    }
}
