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

#[test]
fn contact_augmentations_and_step_options_reach_the_solver() {
    let base = [
        "reproduce",
        "--experiment",
        "3",
        "--case",
        "jaw16",
        "--level",
        "0",
        "--step-ms",
        "20",
        "--comm-ms",
        "20",
        "--json",
    ];
    let plain = one_case(&base);
    let mut with_pass = base.to_vec();
    with_pass.extend(["--contact-augmentations", "1"]);
    let aug = one_case(&with_pass);
    let (p, a) = (
        plain["factorizations"].as_u64().unwrap(),
        aug["factorizations"].as_u64().unwrap(),
    );
    // 20 ms steps: plain rejection halves some of them where the lower lip meets the moving
    // lower teeth, one multiplier pass carries most. Measured on the session-8 anatomy: 35 with
    // the pass, 51 without. (U3L2, this test's scene until then: 77 / 137 on the session-6
    // anatomy; on the session-8 anatomy no 20 ms step of it halves.)
    assert!(a < p, "{a} factorisations with the pass, {p} without");
    assert!(a >= 25, "{a}: fewer solves than 20 ms steps in 500 ms");
}

#[test]
fn a_bad_option_value_is_refused_by_name() {
    for (flag, value) in [
        ("--contact-augmentations", "one"),
        ("--step-ms", "fast"),
        ("--reuse-iterations", "-1"),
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
