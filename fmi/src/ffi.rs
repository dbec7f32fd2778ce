//! The C-ABI shell: the 34 `fmi2*` co-simulation functions. Each one null-checks its pointers,
//! checks the call sequence ([`crate::sequence`]), converts C types, calls the safe
//! [`Instance`], and catches any panic (a panic crossing `extern "C"` would abort the importer)
//! and turns it into `fmi2Error` plus a log line.
//!
//! The functions are `unsafe extern "C"`: the importer promises valid pointers as the FMI standard
//! requires; the shell still refuses NULL where the standard forbids it.
//!
//! A caught panic makes the call return `fmi2Error`, logs `internal error: <panic message>` with
//! status fmi2Error in the category `logStatusError`, and puts the instance in the error state
//! (FMI 2.0 §2.1.3): `fmi2Reset`, `fmi2SetFMUstate` (with a state saved before) and
//! `fmi2FreeInstance` recover or release it.
//!
//! **Test-only fault injection.** When the environment variable `LIPJAW_FMI_INJECT_PANIC` holds
//! the name of an `fmi2*` function at `fmi2Instantiate`, that function panics inside its
//! catch-unwind guard, once per instance: at its first call that passes the call-sequence check
//! (`fmi2Instantiate` itself: that instantiation panics and returns NULL). This is how the tests
//! drive the panic path through the C ABI (fmi/tests/c_abi.rs, tests/python/test_lifecycle.py).
//! A name that is not an injectable function is logged as a warning and ignored; `fmi2FreeInstance`
//! and the two functions without an instance cannot be injected. Never set it in production.

use crate::instance::{Instance, Logger, Status};
use crate::sequence::Call;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2Status` (a C enum: int-sized).
pub type Fmi2Status = c_int;
/// `fmi2Boolean`.
pub type Fmi2Boolean = c_int;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = u32;

/// `fmi2CallbackLogger` (C-variadic; called with the format `"%s"`).
pub type Fmi2CallbackLogger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions`. The memory functions are never used
/// (`canNotUseMemoryManagementFunctions="true"`), so they may be NULL.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    /// Logger (may be NULL: then nothing is logged).
    pub logger: Option<Fmi2CallbackLogger>,
    /// Unused.
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Unused.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Unused (no asynchronous steps).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// Passed back to the logger.
    pub component_environment: *mut c_void,
}

const ERROR: Fmi2Status = Status::Error as Fmi2Status;

/// The test-only fault-injection variable (see the module documentation).
pub const INJECT_PANIC_VAR: &str = "LIPJAW_FMI_INJECT_PANIC";

fn c_string(s: &str) -> CString {
    // Interior NULs would truncate the message; make them visible instead.
    CString::new(s.replace('\0', "\\0")).expect("no interior NUL left")
}

/// A [`Logger`] over the importer's C logger, with the callbacks copied out of the struct.
fn c_logger(cb: &Fmi2CallbackFunctions, instance_name: &str) -> Option<Logger> {
    let f = cb.logger?;
    let env = cb.component_environment;
    let name = c_string(instance_name);
    Some(Box::new(
        move |status: Status, category: &str, msg: &str| {
            let cat = c_string(category);
            let msg = c_string(msg);
            // SAFETY: the importer's logger, called as fmi2CallbackLogger; "%s" keeps any '%' in
            // the message literal for importers that format with vsnprintf.
            unsafe {
                f(
                    env,
                    name.as_ptr(),
                    status as Fmi2Status,
                    cat.as_ptr(),
                    c"%s".as_ptr(),
                    msg.as_ptr(),
                )
            }
        },
    ))
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Runs `f` on the instance behind `c` after the call-sequence check, catching panics.
///
/// # Safety
/// `c` is NULL or a pointer returned by `fmi2Instantiate` and not yet freed.
unsafe fn with_instance(
    c: Fmi2Component,
    call: Call,
    f: impl FnOnce(&mut Instance) -> Status,
) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: per the function's contract.
    let inst = unsafe { &mut *(c as *mut Instance) };
    guarded(inst, call, |inst| match inst.begin(call) {
        Ok(()) => {
            inst.maybe_injected_panic(call);
            f(inst)
        }
        Err(s) => s,
    })
}

/// Runs `f`, turning a panic into `fmi2Error`, a logged error and the error state
/// ([`Instance::fault`]).
fn guarded(inst: &mut Instance, call: Call, f: impl FnOnce(&mut Instance) -> Status) -> Fmi2Status {
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(s) => s as Fmi2Status,
        Err(p) => {
            let what = panic_text(p.as_ref());
            // The logger is the importer's C code; a panic here would be ours only.
            let _ = catch_unwind(AssertUnwindSafe(|| inst.fault(call, &what)));
            ERROR
        }
    }
}

/// The fault-injection request of the environment: `Ok(None)` when unset, `Err(name)` when it
/// names no injectable function.
fn injected_panic() -> Result<Option<&'static str>, String> {
    let Some(v) = std::env::var_os(INJECT_PANIC_VAR) else {
        return Ok(None);
    };
    let v = v.to_string_lossy();
    if v == "fmi2Instantiate" {
        return Ok(Some("fmi2Instantiate"));
    }
    match Call::from_name(&v) {
        Some(c) if c != Call::FreeInstance => Ok(Some(c.name())),
        _ => Err(v.into_owned()),
    }
}

/// A slice from a C array, refusing NULL when `n > 0`.
///
/// # Safety
/// When non-NULL, `p` points to `n` valid elements.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per the function's contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array, refusing NULL when `n > 0`.
///
/// # Safety
/// When non-NULL, `p` points to `n` valid, writable elements.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per the function's contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

fn null_error(inst: &mut Instance, call: Call, what: &str) -> Status {
    arg_error(inst, call, what, "NULL")
}

fn arg_error(inst: &mut Instance, call: Call, what: &str, why: &str) -> Status {
    let msg = format!("{}: {what} is {why}", call.name());
    inst.log(Status::Error, crate::instance::Category::Error, &msg);
    Status::Error
}

/// A C string as UTF-8, or why it is not one: "NULL", or "not UTF-8 (…)" with the bytes shown
/// lossily (FMI strings are UTF-8).
///
/// # Safety
/// NULL or a NUL-terminated string.
unsafe fn c_str<'a>(p: *const c_char) -> Result<&'a str, String> {
    if p.is_null() {
        return Err("NULL".into());
    }
    // SAFETY: per the function's contract.
    let c = unsafe { CStr::from_ptr(p) };
    c.to_str().map_err(|_| {
        format!(
            "not UTF-8 (\"{}\"; FMI strings are UTF-8)",
            String::from_utf8_lossy(c.to_bytes())
        )
    })
}

// ---------------------------------------------------------------------------------------------
// Inquiry, instantiation, logging.

/// `fmi2GetTypesPlatform`: "default".
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: "2.0".
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL (with a logged reason) on a NULL or empty name, a model-exchange
/// request, or a GUID that is not this binary's.
///
/// # Safety
/// String arguments are NULL or NUL-terminated; `functions` is NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    // SAFETY: per the function's contract.
    let cb = unsafe { functions.as_ref() };
    let name = unsafe { c_str(instance_name) };
    let log_error = |msg: &str| {
        if let Some(mut l) = cb.and_then(|cb| c_logger(cb, name.as_deref().unwrap_or("?"))) {
            l(Status::Error, "logStatusError", msg);
        }
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let fail = |msg: &str| {
            log_error(msg);
            std::ptr::null_mut()
        };
        let name = match name.as_deref() {
            Ok("") => Err("empty".to_string()),
            other => other.map_err(Clone::clone),
        };
        let name = match name {
            Ok(n) => n,
            Err(why) => return fail(&format!("fmi2Instantiate: the instance name is {why}")),
        };
        if fmu_type != 1 {
            return fail(
                "fmi2Instantiate: LipJaw is a co-simulation FMU only (fmuType must be fmi2CoSimulation)",
            );
        }
        let guid = match unsafe { c_str(guid) } {
            Ok(g) => g,
            Err(why) => return fail(&format!("fmi2Instantiate: the GUID is {why}")),
        };
        let inject = injected_panic();
        if inject == Ok(Some("fmi2Instantiate")) {
            panic!("fault injected by {INJECT_PANIC_VAR}=fmi2Instantiate");
        }
        let res = match unsafe { c_str(resource_location) } {
            Ok(r) => Some(r),
            Err(_) if resource_location.is_null() => None,
            Err(why) => {
                return fail(&format!("fmi2Instantiate: the resource location is {why}"));
            }
        };
        let logger = cb.and_then(|cb| c_logger(cb, name));
        match Instance::new(name, guid, res, logger, logging_on != 0) {
            Ok(mut i) => {
                match inject {
                    Ok(None) => {}
                    Ok(Some(f)) => i.inject_panic(Call::from_name(f).expect("checked")),
                    Err(v) => i.log(
                        Status::Warning,
                        crate::instance::Category::Warning,
                        &format!(
                            "fmi2Instantiate: {INJECT_PANIC_VAR}={v:?} names no function that can be made to panic; ignored"
                        ),
                    ),
                }
                Box::into_raw(Box::new(i)) as Fmi2Component
            }
            Err(e) => fail(&e),
        }
    }));
    r.unwrap_or_else(|p| {
        let what = panic_text(p.as_ref());
        let _ = catch_unwind(AssertUnwindSafe(|| {
            log_error(&format!("fmi2Instantiate: internal error: {what}"))
        }));
        std::ptr::null_mut()
    })
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or from `fmi2Instantiate`, not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: per the function's contract; the Box came from fmi2Instantiate.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    }));
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `categories` points to `n` NUL-terminated strings (or is NULL when `n == 0`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    let call = Call::SetDebugLogging;
    unsafe {
        with_instance(c, call, |inst| {
            let Some(ptrs) = slice(categories, n) else {
                return null_error(inst, call, "categories");
            };
            let mut names = Vec::with_capacity(n);
            for &p in ptrs {
                match c_str(p) {
                    Ok(s) => names.push(s),
                    Err(why) => return arg_error(inst, call, "a category name", &why),
                }
            }
            inst.set_debug_logging(logging_on != 0, &names)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Life cycle.

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    unsafe {
        with_instance(c, Call::SetupExperiment, |i| {
            i.setup_experiment(
                (tolerance_defined != 0).then_some(tolerance),
                start_time,
                (stop_time_defined != 0).then_some(stop_time),
            )
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with_instance(c, Call::EnterInitializationMode, |i| {
            i.enter_initialization_mode()
        })
    }
}

/// `fmi2ExitInitializationMode`: builds the scene; invalid parameters fail here, by name.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with_instance(c, Call::ExitInitializationMode, |i| {
            i.exit_initialization_mode()
        })
    }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    unsafe { with_instance(c, Call::Terminate, |i| i.terminate()) }
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    unsafe { with_instance(c, Call::Reset, |i| i.reset()) }
}

// ---------------------------------------------------------------------------------------------
// Get and set.

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *mut f64,
) -> Fmi2Status {
    let call = Call::GetReal;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(out)) => i.get_real(vr, out),
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2GetInteger`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *mut c_int,
) -> Fmi2Status {
    let call = Call::GetInteger;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(out)) => i.get_integer(vr, out),
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    let call = Call::GetBoolean;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(out)) => {
                let mut b = vec![false; n];
                let s = i.get_boolean(vr, &mut b);
                if s <= Status::Warning {
                    for (o, x) in out.iter_mut().zip(b) {
                        *o = Fmi2Boolean::from(x);
                    }
                }
                s
            }
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2GetString`: the model has no String variables.
///
/// # Safety
/// `vr` points to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    _value: *mut *const c_char,
) -> Fmi2Status {
    let call = Call::GetString;
    unsafe {
        with_instance(c, call, |i| match slice(vr, n) {
            Some(vr) => i.no_strings(call.name(), vr),
            None => null_error(i, call, "vr"),
        })
    }
}

/// `fmi2SetReal`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *const f64,
) -> Fmi2Status {
    let call = Call::SetReal;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(v)) => i.set_real(vr, v),
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2SetInteger`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *const c_int,
) -> Fmi2Status {
    let call = Call::SetInteger;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(v)) => i.set_integer(vr, v),
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// `vr` and `value` point to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    let call = Call::SetBoolean;
    unsafe {
        with_instance(c, call, |i| match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(v)) => {
                let b: Vec<bool> = v.iter().map(|&x| x != 0).collect();
                i.set_boolean(vr, &b)
            }
            _ => null_error(i, call, "vr or value"),
        })
    }
}

/// `fmi2SetString`: the model has no String variables.
///
/// # Safety
/// `vr` points to `n` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    _value: *const *const c_char,
) -> Fmi2Status {
    let call = Call::SetString;
    unsafe {
        with_instance(c, call, |i| match slice(vr, n) {
            Some(vr) => i.no_strings(call.name(), vr),
            None => null_error(i, call, "vr"),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// FMU state.

/// `fmi2GetFMUstate`: a new state, or the one `*state` points to overwritten.
///
/// # Safety
/// `state` is a valid pointer; `*state` is NULL or a state from this library.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    let call = Call::GetFmuState;
    unsafe {
        with_instance(c, call, |i| {
            let Some(slot) = state.as_mut() else {
                return null_error(i, call, "FMUstate");
            };
            let s = i.get_fmu_state();
            if slot.is_null() {
                *slot = Box::into_raw(Box::new(s)) as Fmi2FmuState;
            } else {
                *(*slot as *mut crate::instance::FmuState) = s;
            }
            Status::Ok
        })
    }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` is NULL or a state from this library.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    let call = Call::SetFmuState;
    unsafe {
        with_instance(c, call, |i| {
            match (state as *const crate::instance::FmuState).as_ref() {
                Some(s) => i.set_fmu_state(s),
                None => null_error(i, call, "FMUstate"),
            }
        })
    }
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `state` is NULL or valid; `*state` is NULL or a state from this library.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    unsafe {
        with_instance(c, Call::FreeFmuState, |_| {
            if let Some(slot) = state.as_mut()
                && !slot.is_null()
            {
                drop(Box::from_raw(*slot as *mut crate::instance::FmuState));
                *slot = std::ptr::null_mut();
            }
            Status::Ok
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` is a state from this library; `size` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    let call = Call::SerializedFmuStateSize;
    unsafe {
        with_instance(c, call, |i| {
            match (
                (state as *const crate::instance::FmuState).as_ref(),
                size.as_mut(),
            ) {
                (Some(s), Some(out)) => {
                    *out = i.serialize(s).len();
                    Status::Ok
                }
                _ => null_error(i, call, "FMUstate or size"),
            }
        })
    }
}

/// `fmi2SerializeFMUstate`: `size` must be at least the serialized size.
///
/// # Safety
/// `state` is a state from this library; `bytes` points to `size` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    let call = Call::SerializeFmuState;
    unsafe {
        with_instance(c, call, |i| {
            let Some(s) = (state as *const crate::instance::FmuState).as_ref() else {
                return null_error(i, call, "FMUstate");
            };
            let data = i.serialize(s);
            if size < data.len() {
                let msg = format!(
                    "{}: buffer of {size} bytes is smaller than the state ({} bytes)",
                    call.name(),
                    data.len()
                );
                i.log(Status::Error, crate::instance::Category::Error, &msg);
                return Status::Error;
            }
            match slice_mut(bytes as *mut u8, data.len()) {
                Some(out) => {
                    out.copy_from_slice(&data);
                    Status::Ok
                }
                None => null_error(i, call, "serializedState"),
            }
        })
    }
}

/// `fmi2DeSerializeFMUstate`: checks the header and the GUID.
///
/// # Safety
/// `bytes` points to `size` bytes; `state` is valid and `*state` NULL or a state from this
/// library.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    let call = Call::DeSerializeFmuState;
    unsafe {
        with_instance(c, call, |i| {
            let (Some(data), Some(slot)) = (slice(bytes as *const u8, size), state.as_mut()) else {
                return null_error(i, call, "serializedState or FMUstate");
            };
            match i.deserialize(data) {
                Ok(s) => {
                    if slot.is_null() {
                        *slot = Box::into_raw(Box::new(s)) as Fmi2FmuState;
                    } else {
                        *(*slot as *mut crate::instance::FmuState) = s;
                    }
                    Status::Ok
                }
                Err(e) => {
                    let msg = format!("{}: {e}", call.name());
                    i.log(Status::Error, crate::instance::Category::Error, &msg);
                    Status::Error
                }
            }
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Unsupported: derivatives.

/// `fmi2GetDirectionalDerivative`: not supported (`providesDirectionalDerivative="false"`).
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _unknown: *const Fmi2ValueReference,
    _n_unknown: usize,
    _known: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    let call = Call::GetDirectionalDerivative;
    unsafe {
        with_instance(c, call, |i| {
            i.unsupported(call, "providesDirectionalDerivative is false: the model has no partial derivatives of outputs")
        })
    }
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _n: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    let call = Call::SetRealInputDerivatives;
    unsafe {
        with_instance(c, call, |i| {
            i.unsupported(
                call,
                "canInterpolateInputs is false: inputs are held constant over a step",
            )
        })
    }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _n: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    let call = Call::GetRealOutputDerivatives;
    unsafe {
        with_instance(c, call, |i| {
            i.unsupported(
                call,
                "maxOutputDerivativeOrder is 0: output derivatives are not computed",
            )
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Stepping and status.

/// `fmi2DoStep`.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    unsafe {
        with_instance(c, Call::DoStep, |i| {
            i.do_step(current_communication_point, communication_step_size)
        })
    }
}

/// `fmi2CancelStep`: steps are never asynchronous, so there is nothing to cancel.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    let call = Call::CancelStep;
    // SAFETY: per the function's contract. No sequence check: the explanation is more useful
    // than "illegal call sequence".
    let inst = unsafe { &mut *(c as *mut Instance) };
    guarded(inst, call, |inst| {
        inst.maybe_injected_panic(call);
        inst.unsupported(
            call,
            "canRunAsynchronuously is false: fmi2DoStep never returns fmi2Pending",
        )
    })
}

const STATUS_KIND_LAST_SUCCESSFUL_TIME: c_int = 2;
const STATUS_KIND_TERMINATED: c_int = 3;

/// `fmi2GetStatus`: only meaningful for pending asynchronous steps, which never occur.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    let call = Call::GetStatus;
    unsafe { with_instance(c, call, |i| i.unsupported_status(call.name(), kind)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` only.
///
/// # Safety
/// `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    let call = Call::GetRealStatus;
    unsafe {
        with_instance(c, call, |i| {
            if kind != STATUS_KIND_LAST_SUCCESSFUL_TIME {
                return i.unsupported_status(call.name(), kind);
            }
            match value.as_mut() {
                Some(v) => {
                    *v = i.last_successful_time();
                    Status::Ok
                }
                None => null_error(i, call, "value"),
            }
        })
    }
}

/// `fmi2GetIntegerStatus`: no Integer status exists in FMI 2.0.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    let call = Call::GetIntegerStatus;
    unsafe { with_instance(c, call, |i| i.unsupported_status(call.name(), kind)) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` only.
///
/// # Safety
/// `value` is valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    let call = Call::GetBooleanStatus;
    unsafe {
        with_instance(c, call, |i| {
            if kind != STATUS_KIND_TERMINATED {
                return i.unsupported_status(call.name(), kind);
            }
            match value.as_mut() {
                Some(v) => {
                    *v = Fmi2Boolean::from(i.terminated());
                    Status::Ok
                }
                None => null_error(i, call, "value"),
            }
        })
    }
}

/// `fmi2GetStringStatus`: only `fmi2PendingStatus`, which never applies.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    let call = Call::GetStringStatus;
    unsafe { with_instance(c, call, |i| i.unsupported_status(call.name(), kind)) }
}
