//! The FMI 3.0 C ABI, written by hand (see docs/fmu.md for why not `fmi-export`): every
//! function of fmi3FunctionTypes.h is exported, so any importer can load the library.
//! Each one checks its pointers, runs [`crate::instance::Instance`] inside
//! `catch_unwind` (a panic becomes `fmi3Error`, never an abort of the importer) and logs
//! every refusal through the importer's logMessage callback. The interfaces this FMU
//! does not offer (model exchange, scheduled execution, clocks, derivatives, non-Float64/
//! Boolean variables) answer `fmi3Error` with a logged reason.

#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::instance::Instance;
use crate::variables::Variant;

pub type Status = c_int;
pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const ERROR: Status = 3;

type Env = *mut c_void;
type Vr = u32;
pub type LogMessage = Option<unsafe extern "C" fn(Env, Status, *const c_char, *const c_char)>;

/// What fmi3Instance points to.
pub struct Component {
    inst: Instance,
    name: CString,
    env: Env,
    log: LogMessage,
    logging_on: bool,
    /// Kinds of notice said already ([`crate::instance::Notice::key`]): each once per
    /// instance, also across rollbacks with setFMUState (cleared by reset).
    said: Vec<&'static str>,
}

impl Component {
    fn log(&self, status: Status, category: &str, message: &str) {
        if let Some(f) = self.log {
            let c = CString::new(category).unwrap_or_default();
            let m = CString::new(message.replace('\0', " ")).unwrap_or_default();
            // SAFETY: the importer's callback, with its environment and C strings that
            // live across the call.
            unsafe { f(self.env, status, c.as_ptr(), m.as_ptr()) };
        }
    }

    /// Info for a debug-logging importer.
    fn info(&self, message: &str) {
        if self.logging_on {
            self.log(OK, "logEvents", message);
        }
    }

    /// The instance's warnings, each kind once (as refusals, whether or not debug logging
    /// is on: the importer needs them to trust the run).
    fn say_notices(&mut self) {
        for n in self.inst.take_notices() {
            if !self.said.contains(&n.key) {
                self.said.push(n.key);
                self.log(WARNING, "logStatusWarning", &n.message);
            }
        }
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `f` on the instance: `Err` and panics are logged and become fmi3Error.
unsafe fn with(
    instance: *mut c_void,
    call: &str,
    f: impl FnOnce(&mut Component) -> Result<(), String>,
) -> Status {
    if instance.is_null() {
        return ERROR;
    }
    let c = &mut *(instance as *mut Component);
    let r = catch_unwind(AssertUnwindSafe(|| f(c)));
    c.say_notices();
    match r {
        Ok(Ok(())) => OK,
        Ok(Err(e)) => {
            c.log(ERROR, "logStatusError", &format!("{call}: {e}"));
            ERROR
        }
        Err(p) => {
            c.log(
                ERROR,
                "logStatusError",
                &format!("{call}: internal error: {}", panic_text(&*p)),
            );
            ERROR
        }
    }
}

unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err("null array".into())
    } else {
        Ok(std::slice::from_raw_parts(p, n))
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err("null array".into())
    } else {
        Ok(std::slice::from_raw_parts_mut(p, n))
    }
}

unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

// ---------------------------------------------------------------------- inquire, create

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: *mut c_void,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    with(instance, "fmi3SetDebugLogging", |c| {
        c.logging_on = logging_on;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const Vr,
    _n_required_intermediate_variables: usize,
    instance_environment: Env,
    log_message: LogMessage,
    _intermediate_update: *const c_void,
) -> *mut c_void {
    let name = text(instance_name);
    let token = text(instantiation_token);
    let refuse = |why: String| {
        if let Some(f) = log_message {
            let c = CString::new("logStatusError").unwrap_or_default();
            let m = CString::new(format!("fmi3InstantiateCoSimulation: {why}")).unwrap_or_default();
            f(instance_environment, ERROR, c.as_ptr(), m.as_ptr());
        }
        std::ptr::null_mut()
    };
    let Some(variant) = Variant::from_token(&token) else {
        return refuse(format!(
            "instantiation token '{token}' is not one of this FMU's ({} or {})",
            Variant::Load.token(),
            Variant::Force.token()
        ));
    };
    if event_mode_used {
        return refuse("this FMU has no event mode (hasEventMode = false)".into());
    }
    let Ok(inst) = catch_unwind(|| Instance::new(variant)) else {
        return refuse("internal error while instantiating".into());
    };
    let c = Component {
        inst,
        name: CString::new(name).unwrap_or_default(),
        env: instance_environment,
        log: log_message,
        logging_on,
        said: Vec::new(),
    };
    c.info(&format!(
        "instantiated {} ({})",
        variant.model_identifier(),
        c.name.to_string_lossy()
    ));
    Box::into_raw(Box::new(c)) as *mut c_void
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    env: Env,
    log_message: LogMessage,
) -> *mut c_void {
    if let Some(f) = log_message {
        f(
            env,
            ERROR,
            c"logStatusError".as_ptr(),
            c"this FMU offers co-simulation only".as_ptr(),
        );
    }
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    env: Env,
    log_message: LogMessage,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> *mut c_void {
    fmi3InstantiateModelExchange(
        std::ptr::null(),
        std::ptr::null(),
        std::ptr::null(),
        false,
        false,
        env,
        log_message,
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: *mut c_void) {
    if !instance.is_null() {
        drop(Box::from_raw(instance as *mut Component));
    }
}

// ---------------------------------------------------------------------- modes

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    with(instance, "fmi3EnterInitializationMode", |c| {
        c.inst.enter_initialization_mode(start_time)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: *mut c_void) -> Status {
    with(instance, "fmi3ExitInitializationMode", |c| {
        c.inst.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: *mut c_void) -> Status {
    with(instance, "fmi3EnterEventMode", |_| {
        Err("this FMU has no event mode (hasEventMode = false)".into())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: *mut c_void) -> Status {
    with(instance, "fmi3Terminate", |c| {
        c.inst.terminate()?;
        if c.inst.step_calls > 0 {
            c.info(&format!(
                "doStep: {} calls, {:.3} us per call on average (measured inside the FMU)",
                c.inst.step_calls,
                1e6 * c.inst.step_seconds / c.inst.step_calls as f64
            ));
        }
        if c.inst.end_stop_steps > 0 {
            c.info(&format!(
                "x met the end stops (clamped) in {} doSteps, at most {:e} m outside the stroke",
                c.inst.end_stop_steps, c.inst.end_stop_max_overshoot
            ));
        }
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: *mut c_void) -> Status {
    with(instance, "fmi3Reset", |c| {
        c.inst.reset();
        c.said.clear();
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: *mut c_void) -> Status {
    with(instance, "fmi3EnterConfigurationMode", |c| {
        c.inst.enter_configuration_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: *mut c_void) -> Status {
    with(instance, "fmi3ExitConfigurationMode", |c| {
        c.inst.exit_configuration_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: *mut c_void) -> Status {
    with(instance, "fmi3EnterStepMode", |_| {
        Err("this FMU has no event mode, so it is in step mode after exitInitializationMode".into())
    })
}

// ---------------------------------------------------------------------- Float64, Boolean

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: *mut c_void,
    vrs: *const Vr,
    n_vrs: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    with(instance, "fmi3GetFloat64", |c| {
        c.inst
            .get_f64(slice(vrs, n_vrs)?, slice_mut(values, n_values)?)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: *mut c_void,
    vrs: *const Vr,
    n_vrs: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    with(instance, "fmi3SetFloat64", |c| {
        c.inst.set_f64(slice(vrs, n_vrs)?, slice(values, n_values)?)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: *mut c_void,
    vrs: *const Vr,
    n_vrs: usize,
    values: *mut bool,
    n_values: usize,
) -> Status {
    with(instance, "fmi3GetBoolean", |c| {
        c.inst
            .get_bool(slice(vrs, n_vrs)?, slice_mut(values, n_values)?)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: *mut c_void,
    vrs: *const Vr,
    n_vrs: usize,
    values: *const bool,
    n_values: usize,
) -> Status {
    with(instance, "fmi3SetBoolean", |c| {
        // Read as bytes: a C caller may pass any non-zero byte for true.
        let raw = slice(values as *const u8, n_values)?;
        let b: Vec<bool> = raw.iter().map(|&x| x != 0).collect();
        c.inst.set_bool(slice(vrs, n_vrs)?, &b)
    })
}

/// Get/set of a variable type the FMU has none of: fine for no variables, else an error.
macro_rules! no_variables_of_type {
    ($($fname:ident : $ty:literal ($($arg:ident : $argty:ty),*)),* $(,)?) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $fname(
            instance: *mut c_void,
            _vrs: *const Vr,
            n_vrs: usize,
            $($arg: $argty),*
        ) -> Status {
            $(let _ = $arg;)*
            with(instance, stringify!($fname), |_| {
                if n_vrs == 0 {
                    Ok(())
                } else {
                    Err(concat!("this FMU has no ", $ty, " variables").into())
                }
            })
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32: "Float32" (values: *mut f32, n: usize),
    fmi3GetInt8: "Int8" (values: *mut i8, n: usize),
    fmi3GetUInt8: "UInt8" (values: *mut u8, n: usize),
    fmi3GetInt16: "Int16" (values: *mut i16, n: usize),
    fmi3GetUInt16: "UInt16" (values: *mut u16, n: usize),
    fmi3GetInt32: "Int32" (values: *mut i32, n: usize),
    fmi3GetUInt32: "UInt32" (values: *mut u32, n: usize),
    fmi3GetInt64: "Int64" (values: *mut i64, n: usize),
    fmi3GetUInt64: "UInt64" (values: *mut u64, n: usize),
    fmi3GetString: "String" (values: *mut *const c_char, n: usize),
    fmi3GetBinary: "Binary" (sizes: *mut usize, values: *mut *const u8, n: usize),
    fmi3GetClock: "Clock" (values: *mut bool),
    fmi3SetFloat32: "Float32" (values: *const f32, n: usize),
    fmi3SetInt8: "Int8" (values: *const i8, n: usize),
    fmi3SetUInt8: "UInt8" (values: *const u8, n: usize),
    fmi3SetInt16: "Int16" (values: *const i16, n: usize),
    fmi3SetUInt16: "UInt16" (values: *const u16, n: usize),
    fmi3SetInt32: "Int32" (values: *const i32, n: usize),
    fmi3SetUInt32: "UInt32" (values: *const u32, n: usize),
    fmi3SetInt64: "Int64" (values: *const i64, n: usize),
    fmi3SetUInt64: "UInt64" (values: *const u64, n: usize),
    fmi3SetString: "String" (values: *const *const c_char, n: usize),
    fmi3SetBinary: "Binary" (sizes: *const usize, values: *const *const u8, n: usize),
    fmi3SetClock: "Clock" (values: *const bool),
    fmi3GetIntervalDecimal: "Clock" (intervals: *mut f64, qualifiers: *mut c_int),
    fmi3GetIntervalFraction: "Clock" (counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int),
    fmi3GetShiftDecimal: "Clock" (shifts: *mut f64),
    fmi3GetShiftFraction: "Clock" (counters: *mut u64, resolutions: *mut u64),
    fmi3SetIntervalDecimal: "Clock" (intervals: *const f64),
    fmi3SetIntervalFraction: "Clock" (counters: *const u64, resolutions: *const u64),
    fmi3SetShiftDecimal: "Clock" (shifts: *const f64),
    fmi3SetShiftFraction: "Clock" (counters: *const u64, resolutions: *const u64),
    fmi3GetOutputDerivatives: "output derivative (maxOutputDerivativeOrder = 0)" (orders: *const i32, values: *mut f64, n: usize),
}

/// A function of an interface this FMU does not offer.
macro_rules! not_offered {
    ($($fname:ident ($($arg:ident : $argty:ty),*) $why:literal),* $(,)?) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $fname(instance: *mut c_void, $($arg: $argty),*) -> Status {
            $(let _ = $arg;)*
            with(instance, stringify!($fname), |_| Err($why.into()))
        }
    )*};
}

not_offered! {
    fmi3GetNumberOfVariableDependencies(vr: Vr, n: *mut usize)
        "variable dependencies are not provided (the model structure lists none)",
    fmi3GetVariableDependencies(dependent: Vr, a: *mut usize, b: *mut Vr, c: *mut usize, d: *mut c_int, n: usize)
        "variable dependencies are not provided (the model structure lists none)",
    fmi3GetDirectionalDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, s: *const f64, ns: usize, o: *mut f64, no: usize)
        "directional derivatives are not provided (providesDirectionalDerivatives = false)",
    fmi3GetAdjointDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, s: *const f64, ns: usize, o: *mut f64, no: usize)
        "adjoint derivatives are not provided (providesAdjointDerivatives = false)",
    fmi3EvaluateDiscreteStates() "this FMU has no event mode",
    fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, c: *mut bool, d: *mut bool, e: *mut bool, t: *mut f64)
        "this FMU has no event mode",
    fmi3EnterContinuousTimeMode() "this FMU offers co-simulation only",
    fmi3CompletedIntegratorStep(a: bool, b: *mut bool, c: *mut bool) "this FMU offers co-simulation only",
    fmi3SetTime(t: f64) "this FMU offers co-simulation only",
    fmi3SetContinuousStates(x: *const f64, n: usize) "this FMU offers co-simulation only",
    fmi3GetContinuousStateDerivatives(x: *mut f64, n: usize) "this FMU offers co-simulation only",
    fmi3GetEventIndicators(x: *mut f64, n: usize) "this FMU offers co-simulation only",
    fmi3GetContinuousStates(x: *mut f64, n: usize) "this FMU offers co-simulation only",
    fmi3GetNominalsOfContinuousStates(x: *mut f64, n: usize) "this FMU offers co-simulation only",
    fmi3GetNumberOfEventIndicators(n: *mut usize) "this FMU offers co-simulation only",
    fmi3GetNumberOfContinuousStates(n: *mut usize) "this FMU offers co-simulation only",
    fmi3ActivateModelPartition(clock: Vr, t: f64) "this FMU offers co-simulation only",
}

// ---------------------------------------------------------------------- stepping

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    with(instance, "fmi3DoStep", |c| {
        if event_handling_needed.is_null()
            || terminate_simulation.is_null()
            || early_return.is_null()
            || last_successful_time.is_null()
        {
            return Err("null output argument".into());
        }
        let start = Instant::now();
        let r = c
            .inst
            .do_step(current_communication_point, communication_step_size);
        c.inst.step_seconds += start.elapsed().as_secs_f64();
        c.inst.step_calls += 1;
        *event_handling_needed = false;
        *terminate_simulation = false;
        *early_return = false;
        *last_successful_time = current_communication_point + communication_step_size;
        r.map(|_| ())
    })
}

// ---------------------------------------------------------------------- FMU state

/// An FMU state is a boxed copy of the instance; a non-null `*state` is overwritten in
/// place (FMI 3.0: the importer may reuse one).
unsafe fn store(state: *mut *mut c_void, inst: Instance) {
    if (*state).is_null() {
        *state = Box::into_raw(Box::new(inst)) as *mut c_void;
    } else {
        *(*state as *mut Instance) = inst;
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(instance: *mut c_void, state: *mut *mut c_void) -> Status {
    with(instance, "fmi3GetFMUState", |c| {
        if state.is_null() {
            return Err("null FMU state pointer".into());
        }
        store(state, c.inst.clone());
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(instance: *mut c_void, state: *mut c_void) -> Status {
    with(instance, "fmi3SetFMUState", |c| {
        if state.is_null() {
            return Err("null FMU state".into());
        }
        let s = &*(state as *const Instance);
        if s.variant != c.inst.variant {
            return Err("the FMU state is of the other variant".into());
        }
        c.inst = s.clone();
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: *mut c_void,
    state: *mut *mut c_void,
) -> Status {
    with(instance, "fmi3FreeFMUState", |_| {
        if !state.is_null() && !(*state).is_null() {
            drop(Box::from_raw(*state as *mut Instance));
            *state = std::ptr::null_mut();
        }
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    with(instance, "fmi3SerializedFMUStateSize", |_| {
        if state.is_null() || size.is_null() {
            return Err("null FMU state or size".into());
        }
        *size = (*(state as *const Instance)).serialize().len();
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: *mut c_void,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    with(instance, "fmi3SerializeFMUState", |_| {
        if state.is_null() {
            return Err("null FMU state".into());
        }
        let b = (*(state as *const Instance)).serialize();
        if b.len() != size {
            return Err(format!("the state takes {} bytes, not {size}", b.len()));
        }
        slice_mut(bytes, size)?.copy_from_slice(&b);
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    with(instance, "fmi3DeserializeFMUState", |c| {
        if state.is_null() {
            return Err("null FMU state pointer".into());
        }
        store(
            state,
            Instance::deserialize(c.inst.variant, slice(bytes, size)?)?,
        );
        Ok(())
    })
}
