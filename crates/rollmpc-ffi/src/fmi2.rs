//! The FMI 2.0 co-simulation interface (FMI 2.0.4 standard, chapters 2 and 4), written against
//! the standard's C signatures: every `fmi2*` function a co-simulation importer may call.
//! Each converts, checks its pointers, and runs the `Instance` method under `catch_unwind`, so
//! a call in the wrong state or with bad arguments is `fmi2Error` with a logged message, never a
//! crash. Memory comes from Rust's allocator (the model description says
//! `canNotUseMemoryManagementFunctions`). Optional capabilities (FMU state, derivatives) are
//! declared absent and their functions return `fmi2Error`.

#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::instance::Instance;
use crate::table::{parse_resource, Params, RESOURCE_FILE};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2String = *const c_char;
pub type fmi2Byte = c_char;
pub type fmi2Status = c_int;

pub const fmi2OK: fmi2Status = 0;
pub const fmi2Warning: fmi2Status = 1;
pub const fmi2Discard: fmi2Status = 2;
pub const fmi2Error: fmi2Status = 3;
pub const fmi2Fatal: fmi2Status = 4;

const FMI2_CO_SIMULATION: c_int = 1;

pub type fmi2CallbackLogger =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);

#[repr(C)]
pub struct fmi2CallbackFunctions {
    pub logger: Option<fmi2CallbackLogger>,
    pub allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// Marks a live component: a pointer that is not one of ours (or one already freed) is
/// refused instead of being used.
const MAGIC: u64 = 0x726f_6c6c_6d70_6332; // "rollmpc2"

/// `repr(C)` with the mark first: `component` reads the first 8 bytes behind a foreign pointer
/// and nothing more (Rust's own layout may put `magic` anywhere, e.g. past the end of a small
/// foreign buffer: the FMI test's 128-byte one segfaulted when `Instance` grew).
#[repr(C)]
struct Component {
    magic: u64,
    name: CString,
    logger: Option<fmi2CallbackLogger>,
    env: fmi2ComponentEnvironment,
    logging_on: bool,
    inst: Instance,
    /// Backing store of the strings fmi2GetString hands out (valid until the next call).
    strings: Vec<CString>,
}

impl Component {
    fn log(&self, status: fmi2Status, msg: &str) {
        if status == fmi2OK && !self.logging_on {
            return;
        }
        let category: &[u8] = match status {
            fmi2OK => b"logAll\0",
            fmi2Warning => b"logStatusWarning\0",
            _ => b"logStatusError\0",
        };
        if let Some(logger) = self.logger {
            // the message is a printf format for the importer: a '%' must be doubled
            let text = CString::new(msg.replace('%', "%%").replace('\0', " ")).unwrap_or_default();
            unsafe { logger(self.env, self.name.as_ptr(), status, category.as_ptr().cast(), text.as_ptr()) };
        }
    }
}

/// The component behind `c`, or None (NULL, not ours, freed).
unsafe fn component<'a>(c: fmi2Component) -> Option<&'a mut Component> {
    let p = c as *mut Component;
    if p.is_null() || (p as usize) % std::mem::align_of::<Component>() != 0 {
        return None;
    }
    // the mark alone first: no reference to a Component is formed over memory that is not one
    if std::ptr::read(p.cast::<u64>()) != MAGIC {
        return None;
    }
    Some(&mut *p)
}

/// Runs `f` on the component: Err(msg) → fmi2Error, logged with the function's name; a panic
/// → fmi2Fatal, logged.
unsafe fn with(c: fmi2Component, func: &str, f: impl FnOnce(&mut Component) -> Result<(), String>) -> fmi2Status {
    let Some(comp) = component(c) else { return fmi2Error };
    let comp_ptr: *mut Component = comp;
    match catch_unwind(AssertUnwindSafe(|| f(&mut *comp_ptr))) {
        Ok(Ok(())) => fmi2OK,
        Ok(Err(msg)) => {
            (*comp_ptr).log(fmi2Error, &format!("{func}: {msg}"));
            fmi2Error
        }
        Err(_) => {
            (*comp_ptr).log(fmi2Fatal, &format!("{func}: internal error (please report)"));
            fmi2Fatal
        }
    }
}

unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    Ok(std::slice::from_raw_parts(p, n))
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    Ok(std::slice::from_raw_parts_mut(p, n))
}

unsafe fn string(s: fmi2String) -> Option<String> {
    (!s.is_null()).then(|| CStr::from_ptr(s).to_string_lossy().into_owned())
}

/// A file: URI (file:///a/b, file:/a/b, file://localhost/a/b) as a path, %XX decoded.
pub fn uri_to_path(uri: &str) -> Option<std::path::PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let rest = rest.strip_prefix("//localhost").or_else(|| rest.strip_prefix("//")).unwrap_or(rest);
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(std::path::PathBuf::from(String::from_utf8(out).ok()?))
}

/// Start values from resources/rollmpc_parameters.txt, checked against the GUID; without a
/// resource location, the paper's presets.
fn start_values(guid: Option<&str>, resources: Option<&str>) -> Result<Params, String> {
    let Some(uri) = resources.filter(|s| !s.is_empty()) else { return Ok(Params::default()) };
    let dir = uri_to_path(uri).ok_or_else(|| format!("fmuResourceLocation {uri:?} is not a file: URI"))?;
    let file = dir.join(RESOURCE_FILE);
    let text = std::fs::read_to_string(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let (file_guid, p) = parse_resource(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    if let Some(g) = guid {
        if g != file_guid {
            return Err(format!("fmuGUID {g} is not this FMU's ({file_guid}): the modelDescription.xml belongs to another build"));
        }
    }
    Ok(p)
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    b"default\0".as_ptr().cast()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    b"2.0\0".as_ptr().cast()
}

/// # Safety
/// Arguments as FMI 2.0 defines them.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let made = catch_unwind(AssertUnwindSafe(|| {
        let cb = functions.as_ref();
        let mut comp = Box::new(Component {
            magic: MAGIC,
            name: CString::new(string(instanceName).unwrap_or_default().replace('\0', " ")).unwrap_or_default(),
            logger: cb.and_then(|f| f.logger),
            env: cb.map(|f| f.componentEnvironment).unwrap_or(std::ptr::null_mut()),
            logging_on: loggingOn != 0,
            inst: Instance::new(Params::default()),
            strings: Vec::new(),
        });
        if fmuType != FMI2_CO_SIMULATION {
            comp.log(fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
            return std::ptr::null_mut();
        }
        match start_values(string(fmuGUID).as_deref(), string(fmuResourceLocation).as_deref()) {
            Ok(p) => comp.inst = Instance::new(p),
            Err(msg) => {
                comp.log(fmi2Error, &format!("fmi2Instantiate: {msg}"));
                return std::ptr::null_mut();
            }
        }
        Box::into_raw(comp) as fmi2Component
    }));
    made.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` from fmi2Instantiate, not used after.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if let Some(comp) = component(c) {
        comp.magic = 0;
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Component))));
    }
}

/// # Safety
/// Arguments as FMI 2.0 defines them.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(c: fmi2Component, loggingOn: fmi2Boolean, _n: usize, _categories: *const fmi2String) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", |comp| {
        comp.logging_on = loggingOn != 0;
        Ok(())
    })
}

/// # Safety
/// Arguments as FMI 2.0 defines them.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    _startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |comp| match comp.inst.state {
        crate::instance::State::Instantiated => Ok(()),
        s => Err(format!("called in state {s:?}")),
    })
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |comp| comp.inst.enter_initialization())
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |comp| comp.inst.exit_initialization())
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |comp| comp.inst.terminate())
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |comp| {
        comp.inst.reset();
        Ok(())
    })
}

macro_rules! getter {
    ($fname:ident, $t:ty, $get:ident, $conv:expr) => {
        /// # Safety
        /// Arrays valid for `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut $t) -> fmi2Status {
            with(c, stringify!($fname), |comp| {
                let vr = slice(vr, nvr, "vr")?;
                let value = slice_mut(value, nvr, "value")?;
                for (v, out) in vr.iter().zip(value.iter_mut()) {
                    *out = ($conv)(comp.inst.$get(*v)?);
                }
                Ok(())
            })
        }
    };
}

macro_rules! setter {
    ($fname:ident, $t:ty, $set:ident, $conv:expr) => {
        /// # Safety
        /// Arrays valid for `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const $t) -> fmi2Status {
            with(c, stringify!($fname), |comp| {
                let vr = slice(vr, nvr, "vr")?;
                let value = slice(value, nvr, "value")?;
                for (v, x) in vr.iter().zip(value.iter()) {
                    comp.inst.$set(*v, ($conv)(*x))?;
                }
                Ok(())
            })
        }
    };
}

getter!(fmi2GetReal, fmi2Real, get_real, |x: f64| x);
getter!(fmi2GetInteger, fmi2Integer, get_integer, |x: i32| x);
getter!(fmi2GetBoolean, fmi2Boolean, get_boolean, |x: bool| x as fmi2Boolean);
setter!(fmi2SetReal, fmi2Real, set_real, |x: f64| x);
setter!(fmi2SetInteger, fmi2Integer, set_integer, |x: i32| x);
setter!(fmi2SetBoolean, fmi2Boolean, set_boolean, |x: c_int| x != 0);

/// # Safety
/// Arrays valid for `nvr` elements; the strings stay valid until the next call on `c`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status {
    with(c, "fmi2GetString", |comp| {
        let vr = slice(vr, nvr, "vr")?;
        let value = slice_mut(value, nvr, "value")?;
        comp.strings.clear();
        for v in vr {
            comp.strings.push(CString::new(comp.inst.get_string(*v)?).unwrap_or_default());
        }
        for (out, s) in value.iter_mut().zip(&comp.strings) {
            *out = s.as_ptr();
        }
        Ok(())
    })
}

/// # Safety
/// Arrays valid for `nvr` elements, each string NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2String) -> fmi2Status {
    with(c, "fmi2SetString", |comp| {
        let vr = slice(vr, nvr, "vr")?;
        let value = slice(value, nvr, "value")?;
        for (v, s) in vr.iter().zip(value) {
            let s = string(*s).ok_or("a string is NULL")?;
            comp.inst.set_string(*v, &s)?;
        }
        Ok(())
    })
}

/// # Safety
/// Arguments as FMI 2.0 defines them.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: fmi2Component, currentCommunicationPoint: fmi2Real, communicationStepSize: fmi2Real, _noSetFMUStatePriorToCurrentPoint: fmi2Boolean) -> fmi2Status {
    with(c, "fmi2DoStep", |comp| comp.inst.do_step(currentCommunicationPoint, communicationStepSize))
}

unsafe fn unsupported(c: fmi2Component, func: &str) -> fmi2Status {
    with(c, func, |_| Err("not supported by this FMU (see modelDescription.xml capability flags)".into()))
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    // doStep never returns fmi2Pending: there is nothing to cancel
    unsupported(c, "fmi2CancelStep")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, _s: *mut fmi2FMUstate) -> fmi2Status {
    unsupported(c, "fmi2GetFMUstate")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, _s: fmi2FMUstate) -> fmi2Status {
    unsupported(c, "fmi2SetFMUstate")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, _s: *mut fmi2FMUstate) -> fmi2Status {
    unsupported(c, "fmi2FreeFMUstate")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, _s: fmi2FMUstate, _size: *mut usize) -> fmi2Status {
    unsupported(c, "fmi2SerializedFMUstateSize")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: fmi2Component, _s: fmi2FMUstate, _b: *mut fmi2Byte, _size: usize) -> fmi2Status {
    unsupported(c, "fmi2SerializeFMUstate")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: fmi2Component, _b: *const fmi2Byte, _size: usize, _s: *mut fmi2FMUstate) -> fmi2Status {
    unsupported(c, "fmi2DeSerializeFMUstate")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _u: *const fmi2ValueReference,
    _nu: usize,
    _k: *const fmi2ValueReference,
    _nk: usize,
    _dk: *const fmi2Real,
    _du: *mut fmi2Real,
) -> fmi2Status {
    unsupported(c, "fmi2GetDirectionalDerivative")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: fmi2Component, _vr: *const fmi2ValueReference, _n: usize, _o: *const fmi2Integer, _v: *const fmi2Real) -> fmi2Status {
    unsupported(c, "fmi2SetRealInputDerivatives")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: fmi2Component, _vr: *const fmi2ValueReference, _n: usize, _o: *const fmi2Integer, _v: *mut fmi2Real) -> fmi2Status {
    unsupported(c, "fmi2GetRealOutputDerivatives")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, _kind: c_int, _value: *mut fmi2Status) -> fmi2Status {
    unsupported(c, "fmi2GetStatus")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, _kind: c_int, _value: *mut fmi2Real) -> fmi2Status {
    unsupported(c, "fmi2GetRealStatus")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, _kind: c_int, _value: *mut fmi2Integer) -> fmi2Status {
    unsupported(c, "fmi2GetIntegerStatus")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, _kind: c_int, _value: *mut fmi2Boolean) -> fmi2Status {
    unsupported(c, "fmi2GetBooleanStatus")
}

/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, _kind: c_int, _value: *mut fmi2String) -> fmi2Status {
    unsupported(c, "fmi2GetStringStatus")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris() {
        assert_eq!(uri_to_path("file:///tmp/a%20b/resources").unwrap(), std::path::PathBuf::from("/tmp/a b/resources"));
        assert_eq!(uri_to_path("file:/tmp/x").unwrap(), std::path::PathBuf::from("/tmp/x"));
        assert_eq!(uri_to_path("file://localhost/tmp/x").unwrap(), std::path::PathBuf::from("/tmp/x"));
        assert!(uri_to_path("http://x").is_none());
    }

    #[test]
    fn foreign_and_null_components_are_refused() {
        unsafe {
            assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.01, 1), fmi2Error);
            let mut junk = [0u64; 16];
            assert_eq!(fmi2EnterInitializationMode(junk.as_mut_ptr().cast()), fmi2Error);
            let c = fmi2Instantiate(b"a\0".as_ptr().cast(), 1, std::ptr::null(), std::ptr::null(), std::ptr::null(), 0, 0);
            assert!(!c.is_null());
            assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), fmi2Error, "before initialisation");
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
            assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), fmi2OK);
            let vr = [0u32, 100];
            assert_eq!(fmi2GetReal(c, vr.as_ptr(), 2, std::ptr::null_mut()), fmi2Error);
            assert_eq!(fmi2GetFMUstate(c, std::ptr::null_mut()), fmi2Error);
            fmi2FreeInstance(c);
            let me = fmi2Instantiate(b"a\0".as_ptr().cast(), 0, std::ptr::null(), std::ptr::null(), std::ptr::null(), 0, 0);
            assert!(me.is_null(), "model exchange refused");
        }
    }
}
