//! The one call-sequence table (FMI 2.0 §4.2.4, co-simulation): for every function that takes an
//! instance, the mask of states in which it may be called. The shell checks it before the
//! instance sees the call; an illegal call is refused with `fmi2Error` and leaves the state as it
//! was.

/// Instance states of the co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between Enter- and ExitInitializationMode.
    InitializationMode,
    /// Ready for the next `fmi2DoStep`.
    StepComplete,
    /// The last `fmi2DoStep` returned `fmi2Discard`; the state is at the last communication point.
    StepFailed,
    /// After `fmi2Terminate`.
    Terminated,
    /// A call failed in a way that leaves the simulation unusable (e.g. invalid parameters at
    /// ExitInitializationMode): only Get, Reset, FMU-state and Free calls remain legal.
    Error,
    /// An internal fault (a caught panic): only `fmi2FreeInstance` remains legal.
    Fatal,
}

impl State {
    /// Bit of the state in a mask.
    pub const fn bit(self) -> u32 {
        1 << (self as u32)
    }
    /// Name for messages.
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "instantiated",
            State::InitializationMode => "initialization mode",
            State::StepComplete => "step complete",
            State::StepFailed => "step failed",
            State::Terminated => "terminated",
            State::Error => "error",
            State::Fatal => "fatal",
        }
    }
}

const INSTANTIATED: u32 = State::Instantiated.bit();
const INIT: u32 = State::InitializationMode.bit();
const STEP_COMPLETE: u32 = State::StepComplete.bit();
const STEP_FAILED: u32 = State::StepFailed.bit();
const TERMINATED: u32 = State::Terminated.bit();
const ERROR: u32 = State::Error.bit();
const FATAL: u32 = State::Fatal.bit();

/// The FMI functions that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Call {
    /// States in which the call is legal.
    pub const fn allowed(self) -> u32 {
        let any_but_fatal = INSTANTIATED | INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR;
        match self {
            Call::SetDebugLogging => any_but_fatal,
            // Freeing must always work, or a faulty instance would leak.
            Call::FreeInstance => any_but_fatal | FATAL,
            Call::SetupExperiment | Call::EnterInitializationMode => INSTANTIATED,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => STEP_COMPLETE | STEP_FAILED,
            Call::Reset => any_but_fatal,
            // Which variables may be read in initialization mode is checked per variable.
            Call::GetReal | Call::GetInteger | Call::GetBoolean | Call::GetString => {
                INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR
            }
            // Which variables may be set in step complete (inputs only) is checked per variable.
            Call::SetReal | Call::SetInteger | Call::SetBoolean | Call::SetString => {
                INSTANTIATED | INIT | STEP_COMPLETE
            }
            Call::GetFmuState
            | Call::SetFmuState
            | Call::FreeFmuState
            | Call::SerializedFmuStateSize
            | Call::SerializeFmuState
            | Call::DeSerializeFmuState => any_but_fatal,
            Call::GetDirectionalDerivative => {
                INIT | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR
            }
            Call::SetRealInputDerivatives => INSTANTIATED | INIT | STEP_COMPLETE,
            Call::GetRealOutputDerivatives => STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR,
            Call::DoStep => STEP_COMPLETE,
            // Only legal while an asynchronous step is pending, which never happens here.
            Call::CancelStep => 0,
            Call::GetStatus
            | Call::GetRealStatus
            | Call::GetIntegerStatus
            | Call::GetBooleanStatus
            | Call::GetStringStatus => STEP_COMPLETE | STEP_FAILED | TERMINATED,
        }
    }

    /// The C function's name.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::FreeInstance => "fmi2FreeInstance",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::FreeFmuState => "fmi2FreeFMUstate",
            Call::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// Whether the call is legal in `state`.
    pub fn is_allowed_in(self, state: State) -> bool {
        self.allowed() & state.bit() != 0
    }
}
