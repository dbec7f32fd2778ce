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
    let base = jaw16(&["--level", "0", "--step-ms", "20", "--comm-ms", "20"]);
    let default = one_case(&base);
    let mut plain = base.clone();
    plain.extend(["--contact-iterations", "0"]);
    let mut with_pass = plain.clone();
    with_pass.extend(["--contact-augmentations", "1"]);
    let (plain, aug) = (one_case(&plain), one_case(&with_pass));
    let solves = |c: &serde_json::Value| c["factorizations"].as_u64().unwrap();
    let (p, i, a) = (solves(&plain), solves(&default), solves(&aug));
    // 20 ms steps: plain rejection halves some of them where the lower lip meets the moving
    // lower teeth; the default contact iteration, or one multiplier pass, carries most.
    // Measured in session 12: 101 solves plain (38 halvings), 53 with the iteration (11), 48
    // with the pass (10). (Session 8: 51 plain, 35 with the pass; U3L2, this test's scene until
    // then: 77 / 137 on the session-6 anatomy; on the session-8 anatomy no 20 ms step of it
    // halves.)
    assert!(i < p, "{i} factorisations with the iteration, {p} without");
    assert!(a < p, "{a} factorisations with the pass, {p} without");
    assert!(
        a.min(i) >= 25,
        "{a}, {i}: fewer solves than 20 ms steps in 500 ms"
    );
}

#[test]
fn the_local_error_control_or_deeper_halving_carries_steps_that_fail_without() {
    // Measured in sessions 9 and 10: with the deep attachments' edges at 21 / 21 mm (the
    // defaults are 20.9 / 21.2) and the local error control off, one 10 ms step of jaw16 is
    // accepted with a 1.1 mm error estimate; the next holds a cascade of lips–upper-teeth
    // contact onsets that eight halvings do not resolve; twelve do (142 solves). With the
    // default control (0.5 mm) the inaccurate step is halved and the run takes 52 solves.
    // Without the error control the default contact iteration (session 12) fails even at depth
    // 12 (lips–upper-teeth 0.505 mm deep): it accepts steps that plain halving would have split,
    // and without the control nothing checks their error. So the runs without the control here
    // halve plainly.
    let base = jaw16(&[
        "--anatomy",
        "maxillaAttachmentHeight=21",
        "--anatomy",
        "mandibleAttachmentDepth=21",
    ]);
    let mut off = base.clone();
    off.extend(["--max-step-error-mm", "inf", "--contact-iterations", "0"]);
    let out = lipjaw(&off);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("maxPenetrationIncrease"),
        "the scenario no longer exhausts the default halvings: {err}"
    );
    let mut deeper = off.clone();
    deeper.extend(["--max-substep-depth", "12"]);
    let controlled = one_case(&base);
    for c in [one_case(&deeper), controlled.clone()] {
        let jaw = c["jaw_opening"].as_f64().unwrap();
        assert!((jaw - 16.0).abs() < 0.5, "jaw opening {jaw} mm");
    }
    let solves = controlled["newton_iterations"].as_u64().unwrap();
    assert!(solves < 80, "{solves} solves with the error control");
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
