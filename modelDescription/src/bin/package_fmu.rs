//! `lipjaw-package-fmu`: writes modelDescription.xml and documentation/index.html from the table
//! and zips them with the release cdylib into `target/fmu/LipJaw.fmu`.
//!
//! Usage: `lipjaw-package-fmu [--so PATH] [--out DIR] [--keep-debug]` or
//! `lipjaw-package-fmu --markdown`.
//! Defaults: `--so` the `libLipJaw.so` beside this binary (the same cargo profile directory),
//! `--out <workspace>/target/fmu`.
//! The library goes into the archive without its debug info (`strip --strip-debug`, else
//! `objcopy --strip-debug`, on a temporary copy: the release profile keeps `debug = 1` for
//! profiling, and rebuilding without it would cost CI a second release build); `--keep-debug`
//! packs it as built. Without either tool it is packed as built, with a note on stderr.
//! `SOURCE_DATE_EPOCH`, when set, fixes generationDateAndTime (reproducible builds).

use lipjaw_model_description::{doc, model, package, xml};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::{SystemTime, UNIX_EPOCH};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lipjaw-package-fmu: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = manifest.parent().map_or(manifest.clone(), PathBuf::from);
    // The cdylib beside this binary: `cargo run --release` puts both in the same profile
    // directory, wherever CARGO_TARGET_DIR, build.target-dir or --target put it (a fixed
    // `target/release` would pack a stale library from an earlier build there).
    let mut so = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join("libLipJaw.so")))
        .unwrap_or_else(|| root.join("target/release/libLipJaw.so"));
    let mut out = root.join("target/fmu");
    let mut keep_debug = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--markdown" => {
                print!("{}", doc::markdown_table(model()));
                return Ok(());
            }
            "--so" => so = args.next().ok_or("--so needs a path")?.into(),
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            "--keep-debug" => keep_debug = true,
            "-h" | "--help" => {
                println!(
                    "usage: lipjaw-package-fmu [--so PATH] [--out DIR] [--keep-debug] | --markdown"
                );
                return Ok(());
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let secs = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(s) => s
            .parse::<u64>()
            .map_err(|e| format!("SOURCE_DATE_EPOCH: {e}"))?,
        Err(_) => SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_err(|e| e.to_string())?
            .as_secs(),
    };
    let table = model();
    let md = xml::model_description_xml(table, &xml::utc_timestamp(secs));
    let html = doc::index_html(table);
    let lib = std::fs::read(&so)
        .map_err(|e| format!("{}: {e} (build the cdylib first)", so.display()))?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let lib = if keep_debug {
        lib
    } else {
        without_debug_info(lib, &out)?
    };
    let fmu = package::fmu_bytes(&md, &html, &lib).map_err(|e| e.to_string())?;
    let path = out.join(format!(
        "{}.fmu",
        lipjaw_model_description::MODEL_IDENTIFIER
    ));
    std::fs::write(&path, fmu).map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::write(out.join("modelDescription.xml"), &md).map_err(|e| e.to_string())?;
    println!("wrote {} (GUID {})", path.display(), table.guid());
    Ok(())
}

/// `lib` with its debug sections removed by `strip --strip-debug` (or `objcopy --strip-debug`)
/// run on a temporary copy in `dir`; `lib` itself, with a note, when neither tool runs. The
/// symbol tables stay, so backtraces still name functions.
fn without_debug_info(lib: Vec<u8>, dir: &Path) -> Result<Vec<u8>, String> {
    let tmp = dir.join(format!(
        ".{}-{}.so.tmp",
        lipjaw_model_description::MODEL_IDENTIFIER,
        std::process::id()
    ));
    let mut notes = Vec::new();
    for tool in ["strip", "objcopy"] {
        std::fs::write(&tmp, &lib).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let run = Command::new(tool).arg("--strip-debug").arg(&tmp).output();
        let result = match run {
            Ok(o) if o.status.success() => std::fs::read(&tmp).map_err(|e| e.to_string()),
            Ok(o) => Err(format!(
                "{tool} --strip-debug failed ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            )),
            Err(e) => Err(format!("{tool}: {e}")),
        };
        let _ = std::fs::remove_file(&tmp);
        match result {
            Ok(stripped) => {
                println!(
                    "library: {} -> {} bytes ({tool} --strip-debug)",
                    lib.len(),
                    stripped.len()
                );
                return Ok(stripped);
            }
            Err(e) => notes.push(e),
        }
    }
    eprintln!(
        "lipjaw-package-fmu: note: the library is packed with its debug info ({})",
        notes.join("; ")
    );
    Ok(lib)
}
