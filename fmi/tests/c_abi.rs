//! Loads the built cdylib with libloading and drives it through the C ABI, as an importer does:
//! the exported symbol list, a short co-simulation with a logger that collects messages, FMU
//! state get/set/serialize, reset, and the error paths.

use LipJaw::ffi::{Fmi2CallbackFunctions, Fmi2CallbackLogger};
use libloading::Library;
use lipjaw_model_description::model;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::PathBuf;
use std::sync::Mutex;

const OK: c_int = 0;
const WARNING: c_int = 1;
const ERROR: c_int = 3;

const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

fn library_path() -> PathBuf {
    // Under `cargo test` the cdylib sits next to the test binary (target/<profile>/deps/).
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    for dir in [deps, deps.parent().unwrap()] {
        let p = dir.join("libLipJaw.so");
        if p.exists() {
            return p;
        }
    }
    panic!("libLipJaw.so not found next to {}", exe.display());
}

type Log = Mutex<Vec<(c_int, String, String)>>;

/// The collecting logger. It is declared with the variadic signature's fixed arguments plus one
/// string: the FMU always calls with the format "%s" and exactly one argument, and on x86-64
/// System V a variadic call passes those in the same registers as this non-variadic function
/// reads (Rust cannot define C-variadic functions on stable).
unsafe extern "C" fn collect(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let s = |p| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    assert_eq!(s(format), "%s", "the FMU must format with %s");
    log.lock().unwrap().push((status, s(category), s(message)));
}

struct Api {
    lib: Library,
}

macro_rules! f {
    ($api:expr, $name:literal : $ty:ty) => {{
        let sym: libloading::Symbol<$ty> = unsafe { $api.lib.get($name.as_bytes()) }.unwrap();
        *sym
    }};
}

type Inst = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const Fmi2CallbackFunctions,
    c_int,
    c_int,
) -> *mut c_void;
type C0 = unsafe extern "C" fn(*mut c_void) -> c_int;
type Free = unsafe extern "C" fn(*mut c_void);
type Setup = unsafe extern "C" fn(*mut c_void, c_int, f64, f64, c_int, f64) -> c_int;
type GetR = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64) -> c_int;
type SetR = unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64) -> c_int;
type GetI = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut c_int) -> c_int;
type SetI = unsafe extern "C" fn(*mut c_void, *const u32, usize, *const c_int) -> c_int;
type Step = unsafe extern "C" fn(*mut c_void, f64, f64, c_int) -> c_int;
type GetSt = unsafe extern "C" fn(*mut c_void, *mut *mut c_void) -> c_int;
type SetSt = unsafe extern "C" fn(*mut c_void, *mut c_void) -> c_int;
type Size = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut usize) -> c_int;
type Ser = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_char, usize) -> c_int;
type De = unsafe extern "C" fn(*mut c_void, *const c_char, usize, *mut *mut c_void) -> c_int;
type Dbg = unsafe extern "C" fn(*mut c_void, c_int, usize, *const *const c_char) -> c_int;
type RStat = unsafe extern "C" fn(*mut c_void, c_int, *mut f64) -> c_int;
type BStat = unsafe extern "C" fn(*mut c_void, c_int, *mut c_int) -> c_int;
type DirDer = unsafe extern "C" fn(
    *mut c_void,
    *const u32,
    usize,
    *const u32,
    usize,
    *const f64,
    *mut f64,
) -> c_int;

fn vr(name: &str) -> u32 {
    model().by_name(name).unwrap().value_reference
}

fn callbacks(log: &Log) -> Fmi2CallbackFunctions {
    let logger: Fmi2CallbackLogger = unsafe { std::mem::transmute(collect as *const ()) };
    Fmi2CallbackFunctions {
        logger: Some(logger),
        // Some importers pass NULL memory functions: must be fine.
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}

fn has(log: &Log, status: c_int, needle: &str) -> bool {
    log.lock()
        .unwrap()
        .iter()
        .any(|(s, _, m)| *s == status && m.contains(needle))
}

#[test]
fn exports_exactly_the_34_fmi2_functions() {
    let out = std::process::Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(library_path())
        .output()
        .expect("nm runs");
    assert!(out.status.success());
    let mut syms: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().nth(2).map(str::to_string))
        .collect();
    syms.sort();
    let mut want: Vec<String> = FMI2_FUNCTIONS.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(syms, want);
}

#[test]
fn co_simulation_through_the_c_abi() {
    let api = Api {
        lib: unsafe { Library::new(library_path()) }.unwrap(),
    };
    let instantiate = f!(api, "fmi2Instantiate": Inst);
    let free = f!(api, "fmi2FreeInstance": Free);
    let setup = f!(api, "fmi2SetupExperiment": Setup);
    let enter = f!(api, "fmi2EnterInitializationMode": C0);
    let exit = f!(api, "fmi2ExitInitializationMode": C0);
    let terminate = f!(api, "fmi2Terminate": C0);
    let reset = f!(api, "fmi2Reset": C0);
    let get_real = f!(api, "fmi2GetReal": GetR);
    let set_real = f!(api, "fmi2SetReal": SetR);
    let get_int = f!(api, "fmi2GetInteger": GetI);
    let get_bool = f!(api, "fmi2GetBoolean": GetI);
    let set_int = f!(api, "fmi2SetInteger": SetI);
    let do_step = f!(api, "fmi2DoStep": Step);
    let get_state = f!(api, "fmi2GetFMUstate": GetSt);
    let set_state = f!(api, "fmi2SetFMUstate": SetSt);
    let free_state = f!(api, "fmi2FreeFMUstate": GetSt);
    let ser_size = f!(api, "fmi2SerializedFMUstateSize": Size);
    let serialize = f!(api, "fmi2SerializeFMUstate": Ser);
    let deserialize = f!(api, "fmi2DeSerializeFMUstate": De);
    let debug = f!(api, "fmi2SetDebugLogging": Dbg);
    let real_status = f!(api, "fmi2GetRealStatus": RStat);
    let bool_status = f!(api, "fmi2GetBooleanStatus": BStat);
    let dir_der = f!(api, "fmi2GetDirectionalDerivative": DirDer);
    let version = f!(api, "fmi2GetVersion": unsafe extern "C" fn() -> *const c_char);
    assert_eq!(
        unsafe { CStr::from_ptr(version()) }.to_str().unwrap(),
        "2.0"
    );

    let log: Log = Mutex::new(vec![]);
    let cb = callbacks(&log);
    let name = CString::new("lipjaw1").unwrap();
    let guid = CString::new(model().guid()).unwrap();
    let res = CString::new("file:///tmp/a%20b/resources/").unwrap();

    unsafe {
        // A wrong GUID or an empty name: NULL with a logged reason.
        let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
        let c = instantiate(name.as_ptr(), 1, bad.as_ptr(), res.as_ptr(), &cb, 0, 1);
        assert!(c.is_null());
        assert!(has(&log, ERROR, "GUID"));
        let empty = CString::new("").unwrap();
        assert!(instantiate(empty.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 1).is_null());
        assert!(has(&log, ERROR, "instance name is empty"));
        assert!(instantiate(std::ptr::null(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 1).is_null());
        assert!(has(&log, ERROR, "instance name is NULL"));
        // Latin-1 "M\xfcller": refused by name, the bytes shown.
        let latin1 = CString::new(vec![b'M', 0xfc, b'l', b'l', b'e', b'r']).unwrap();
        assert!(instantiate(latin1.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 1).is_null());
        assert!(has(
            &log,
            ERROR,
            "instance name is not UTF-8 (\"M\u{fffd}ller\""
        ));
        assert!(instantiate(name.as_ptr(), 0, guid.as_ptr(), res.as_ptr(), &cb, 0, 1).is_null());

        let c = instantiate(name.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 1);
        assert!(!c.is_null());
        // NULL resource location is accepted too.
        let c_null_res = instantiate(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
        assert!(!c_null_res.is_null());
        free(c_null_res);

        let unknown = CString::new("logNo%sSuch%d").unwrap();
        assert_eq!(debug(c, 1, 1, [unknown.as_ptr()].as_ptr()), ERROR);
        assert!(
            has(&log, ERROR, "logNo%sSuch%d"),
            "a % in a message stays literal"
        );
        assert_eq!(debug(c, 1, 0, std::ptr::null()), OK);

        let outputs = [
            "lips.upperProtrusion",
            "lips.openingArea",
            "jaw.opening",
            "diagnostics.maxVolumeChange",
        ]
        .map(vr);
        let mut y = [f64::NAN; 4];
        // Get is illegal before initialisation.
        assert_eq!(get_real(c, outputs.as_ptr(), 4, y.as_mut_ptr()), ERROR);
        assert!(has(&log, ERROR, "illegal call sequence"));

        assert_eq!(setup(c, 0, 0.0, 0.0, 1, 0.5), OK);
        assert_eq!(enter(c), OK);
        // Initial unknowns are readable in initialisation mode; inputs are not.
        assert_eq!(get_real(c, outputs.as_ptr(), 4, y.as_mut_ptr()), OK);
        assert!(y.iter().all(|v| v.is_finite()));
        let s1 = vr("OO.upper.S1");
        assert_eq!(get_real(c, &s1, 1, y.as_mut_ptr()), ERROR);
        assert_eq!(exit(c), OK);

        // Inputs: clamped with a warning; NaN refused naming the variable, state unchanged.
        let s2 = vr("OO.upper.S2");
        assert_eq!(set_real(c, &s1, 1, &0.5), OK);
        assert_eq!(
            set_real(c, [s1, s2].as_ptr(), 2, [0.25, f64::NAN].as_ptr()),
            ERROR
        );
        assert!(has(&log, ERROR, "OO.upper.S2"));
        let mut a = [0.0];
        get_real(c, &s1, 1, a.as_mut_ptr());
        assert_eq!(a[0], 0.5, "a refused call changes nothing");
        assert_eq!(set_real(c, &s2, 1, &1.5), WARNING);
        assert!(has(&log, WARNING, "clamped"));
        assert_eq!(
            set_real(c, &99_999, 1, &0.1),
            ERROR,
            "unknown value reference"
        );
        // Parameters are fixed after initialisation.
        assert_eq!(set_int(c, &vr("mesh.level"), 1, &0), ERROR);

        let h = 0.005;
        let mut t = 0.0;
        for _ in 0..3 {
            assert_eq!(do_step(c, t, h, 1), OK);
            t += h;
        }
        assert_eq!(get_real(c, outputs.as_ptr(), 4, y.as_mut_ptr()), OK);
        assert!(
            y.iter().all(|v| v.is_finite()),
            "outputs are never NaN: {y:?}"
        );
        let mut n = [0; 3];
        let diag = [
            "diagnostics.newtonIterations",
            "diagnostics.substeps",
            "diagnostics.internalSteps",
        ]
        .map(vr);
        assert_eq!(get_int(c, diag.as_ptr(), 3, n.as_mut_ptr()), OK);
        assert!(
            n[2] >= 1,
            "at least one internal step per communication step: {n:?}"
        );
        let mut closed = [7];
        assert_eq!(get_bool(c, &vr("lips.closed"), 1, closed.as_mut_ptr()), OK);
        assert!(closed[0] == 0 || closed[0] == 1);
        // Type mismatch: a Real through GetInteger.
        assert_eq!(get_int(c, &s1, 1, n.as_mut_ptr()), ERROR);

        // Step arguments.
        assert_eq!(
            do_step(c, t + 0.001, h, 1),
            ERROR,
            "wrong communication point"
        );
        assert_eq!(do_step(c, t, 0.0, 1), ERROR, "zero step");
        assert_eq!(do_step(c, t, -h, 1), ERROR, "negative step");
        assert_eq!(do_step(c, t, 1.0, 1), ERROR, "past the stop time");
        assert_eq!(dir_der(c, &s1, 1, &s1, 1, &1.0, a.as_mut_ptr()), ERROR);
        assert!(has(&log, ERROR, "not supported"));

        // FMU state: save, step on, restore; serialize into a second instance.
        let mut st: *mut c_void = std::ptr::null_mut();
        assert_eq!(get_state(c, &mut st), OK);
        assert!(!st.is_null());
        let mut size = 0usize;
        assert_eq!(ser_size(c, st, &mut size), OK);
        let mut buf = vec![0 as c_char; size];
        assert_eq!(serialize(c, st, buf.as_mut_ptr(), size), OK);
        assert_eq!(
            serialize(c, st, buf.as_mut_ptr(), size - 1),
            ERROR,
            "buffer too small"
        );
        assert_eq!(do_step(c, t, h, 0), OK);
        let mut lst = 0.0;
        assert_eq!(real_status(c, 2, &mut lst), OK);
        assert!((lst - (t + h)).abs() < 1e-12);
        assert_eq!(set_state(c, st), OK);
        assert_eq!(real_status(c, 2, &mut lst), OK);
        assert!((lst - t).abs() < 1e-12, "restored to the saved time");
        get_real(c, &s1, 1, a.as_mut_ptr());
        assert_eq!(a[0], 0.5);

        let name2 = CString::new("lipjaw2").unwrap();
        let c2 = instantiate(name2.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 0);
        let mut st2: *mut c_void = std::ptr::null_mut();
        assert_eq!(deserialize(c2, buf.as_ptr(), size, &mut st2), OK);
        assert_eq!(set_state(c2, st2), OK);
        let mut corrupt = buf.clone();
        corrupt[12] ^= 1;
        let mut st3: *mut c_void = std::ptr::null_mut();
        assert_eq!(deserialize(c2, corrupt.as_ptr(), size, &mut st3), ERROR);
        assert!(st3.is_null());
        // Both continue identically.
        assert_eq!(do_step(c, t, h, 0), OK);
        assert_eq!(do_step(c2, t, h, 0), OK);
        let (mut y1, mut y2) = ([0.0; 4], [0.0; 4]);
        get_real(c, outputs.as_ptr(), 4, y1.as_mut_ptr());
        get_real(c2, outputs.as_ptr(), 4, y2.as_mut_ptr());
        assert_eq!(y1.map(f64::to_bits), y2.map(f64::to_bits));
        assert_eq!(free_state(c, &mut st), OK);
        assert!(st.is_null());
        assert_eq!(free_state(c2, &mut st2), OK);

        // Terminate, then Reset restores the start values.
        assert_eq!(terminate(c), OK);
        let mut term = 0;
        assert_eq!(bool_status(c, 3, &mut term), OK);
        assert_eq!(term, 1);
        assert_eq!(do_step(c, t + h, h, 0), ERROR, "no steps after terminate");
        assert_eq!(reset(c), OK);
        assert_eq!(enter(c), OK);
        assert_eq!(exit(c), OK);
        get_real(c, &s1, 1, a.as_mut_ptr());
        assert_eq!(a[0], 0.0, "start value restored");
        assert_eq!(do_step(c, 0.0, h, 1), OK, "time restarts at the start time");

        // An invalid parameter fails ExitInitializationMode by name; Terminate afterwards is
        // refused cleanly.
        assert_eq!(reset(c), OK);
        assert_eq!(set_real(c, &vr("material.c10"), 1, &-1.0), OK);
        assert_eq!(enter(c), OK);
        assert_eq!(exit(c), ERROR);
        assert!(has(&log, ERROR, "material.c10"));
        assert_eq!(terminate(c), ERROR);
        free(c2);
        free(c);
        free(std::ptr::null_mut());
    }
    assert!(
        log.lock()
            .unwrap()
            .iter()
            .all(|(_, cat, _)| cat.starts_with("log"))
    );
}

#[test]
fn instances_in_two_threads_are_independent() {
    let path = library_path();
    let run = move |level: f64| {
        let api = Api {
            lib: unsafe { Library::new(&path) }.unwrap(),
        };
        let instantiate = f!(api, "fmi2Instantiate": Inst);
        let enter = f!(api, "fmi2EnterInitializationMode": C0);
        let exit = f!(api, "fmi2ExitInitializationMode": C0);
        let set_real = f!(api, "fmi2SetReal": SetR);
        let get_real = f!(api, "fmi2GetReal": GetR);
        let do_step = f!(api, "fmi2DoStep": Step);
        let free = f!(api, "fmi2FreeInstance": Free);
        let log: Log = Mutex::new(vec![]);
        let cb = callbacks(&log);
        let name = CString::new(format!("t{level}")).unwrap();
        let guid = CString::new(model().guid()).unwrap();
        unsafe {
            let c = instantiate(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
            assert_eq!(enter(c), OK);
            assert_eq!(exit(c), OK);
            let s1 = vr("OO.lower.D4");
            assert_eq!(set_real(c, &s1, 1, &level), OK);
            let mut t = 0.0;
            for _ in 0..20 {
                assert_eq!(do_step(c, t, 0.005, 1), OK);
                t += 0.005;
            }
            let mut a = [0.0];
            get_real(c, &s1, 1, a.as_mut_ptr());
            free(c);
            a[0]
        }
    };
    let r2 = run.clone();
    let h1 = std::thread::spawn(move || run(0.2));
    let h2 = std::thread::spawn(move || r2(0.7));
    assert_eq!(h1.join().unwrap(), 0.2);
    assert_eq!(h2.join().unwrap(), 0.7);
}

const PANIC_TEST: &str = "a_caught_panic_is_an_error_state_that_set_state_and_reset_recover";

/// A panic inside fmi2DoStep, driven with the test-only fault injection
/// (`LIPJAW_FMI_INJECT_PANIC`, read at fmi2Instantiate). The test re-runs itself alone in a child
/// process with the variable set: setting it in this multi-threaded process would arm the other
/// tests' instances too.
#[test]
fn a_caught_panic_is_an_error_state_that_set_state_and_reset_recover() {
    if std::env::var(LipJaw::ffi::INJECT_PANIC_VAR).as_deref() != Ok("fmi2DoStep") {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", PANIC_TEST, "--test-threads=1", "--nocapture"])
            .env(LipJaw::ffi::INJECT_PANIC_VAR, "fmi2DoStep")
            .output()
            .expect("the test binary runs");
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "child failed:\n{text}");
        assert!(
            text.contains("1 passed"),
            "the child did not run the test:\n{text}"
        );
        assert!(
            text.contains("fault injected"),
            "no panic in the child:\n{text}"
        );
        return;
    }
    let api = Api {
        lib: unsafe { Library::new(library_path()) }.unwrap(),
    };
    let instantiate = f!(api, "fmi2Instantiate": Inst);
    let free = f!(api, "fmi2FreeInstance": Free);
    let enter = f!(api, "fmi2EnterInitializationMode": C0);
    let exit = f!(api, "fmi2ExitInitializationMode": C0);
    let reset = f!(api, "fmi2Reset": C0);
    let get_real = f!(api, "fmi2GetReal": GetR);
    let do_step = f!(api, "fmi2DoStep": Step);
    let get_state = f!(api, "fmi2GetFMUstate": GetSt);
    let set_state = f!(api, "fmi2SetFMUstate": SetSt);
    let free_state = f!(api, "fmi2FreeFMUstate": GetSt);
    let log: Log = Mutex::new(vec![]);
    let cb = callbacks(&log);
    let name = CString::new("panicky").unwrap();
    let guid = CString::new(model().guid()).unwrap();
    let outputs = ["lips.upperProtrusion", "lips.openingArea", "jaw.opening"].map(vr);
    let h = 0.005;
    unsafe {
        let c = instantiate(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
        assert!(!c.is_null());
        assert_eq!(enter(c), OK);
        assert_eq!(exit(c), OK);
        let mut saved: *mut c_void = std::ptr::null_mut();
        assert_eq!(get_state(c, &mut saved), OK);

        // The panic: fmi2Error, logged as an error (not fatal), error state.
        assert_eq!(do_step(c, 0.0, h, 0), ERROR);
        {
            let l = log.lock().unwrap();
            assert!(
                l.iter().any(|(s, cat, m)| *s == ERROR
                    && cat == "logStatusError"
                    && m.contains("fmi2DoStep: internal error: fault injected")),
                "{l:?}"
            );
            assert!(l.iter().all(|(s, _, _)| *s != 4), "fmi2Fatal logged: {l:?}");
        }
        let mut y = [0.0; 3];
        assert_eq!(
            get_real(c, outputs.as_ptr(), 3, y.as_mut_ptr()),
            OK,
            "Get is legal in the error state"
        );
        assert_eq!(do_step(c, 0.0, h, 0), ERROR);
        assert!(has(&log, ERROR, "not allowed in state error"));

        // fmi2SetFMUstate with the state saved before recovers a working instance.
        assert_eq!(set_state(c, saved), OK);
        assert_eq!(do_step(c, 0.0, h, 0), OK, "the injection fires once");
        let mut y1 = [0.0; 3];
        assert_eq!(get_real(c, outputs.as_ptr(), 3, y1.as_mut_ptr()), OK);
        assert_eq!(do_step(c, h, h, 0), OK);

        // So does fmi2Reset: the same first step, bit for bit.
        assert_eq!(reset(c), OK);
        assert_eq!(enter(c), OK);
        assert_eq!(exit(c), OK);
        assert_eq!(do_step(c, 0.0, h, 0), OK);
        let mut y2 = [0.0; 3];
        assert_eq!(get_real(c, outputs.as_ptr(), 3, y2.as_mut_ptr()), OK);
        assert_eq!(y1.map(f64::to_bits), y2.map(f64::to_bits));
        assert_eq!(free_state(c, &mut saved), OK);
        free(c);

        // Without a logger (NULL logger, then NULL callbacks): an illegal call, the panic, a
        // reset, a step and the free must not crash.
        let mut quiet = callbacks(&log);
        quiet.logger = None;
        let before = log.lock().unwrap().len();
        for functions in [&quiet as *const Fmi2CallbackFunctions, std::ptr::null()] {
            let c = instantiate(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                std::ptr::null(),
                functions,
                0,
                1,
            );
            assert!(!c.is_null());
            assert_eq!(get_real(c, outputs.as_ptr(), 3, y.as_mut_ptr()), ERROR);
            assert_eq!(enter(c), OK);
            assert_eq!(exit(c), OK);
            assert_eq!(do_step(c, 0.0, h, 0), ERROR, "the injected panic");
            assert_eq!(reset(c), OK);
            assert_eq!(enter(c), OK);
            assert_eq!(exit(c), OK);
            assert_eq!(do_step(c, 0.0, h, 0), OK);
            free(c);
        }
        assert_eq!(
            log.lock().unwrap().len(),
            before,
            "nothing reached a logger"
        );
    }
}
