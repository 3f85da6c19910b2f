//! The FMI 2.0 co-simulation state machine (FMI 2.0.4, section 4.2.4).

/// The state an instance is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep.
    StepComplete,
    /// The model failed during a step; outputs still readable.
    StepFailed,
    /// After fmi2Terminate.
    Terminated,
    /// A call returned fmi2Error; only reading, reset and free are allowed.
    Error,
}

impl State {
    const fn bit(self) -> u8 {
        1 << self as u8
    }

    /// Whether `call` is allowed in this state.
    pub fn allows(self, call: Call) -> bool {
        call.allowed_states() & self.bit() != 0
    }
}

/// The groups of FMI functions that share the same allowed states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// fmi2SetupExperiment, fmi2EnterInitializationMode.
    Setup,
    /// fmi2ExitInitializationMode.
    ExitInitialization,
    /// fmi2Terminate.
    Terminate,
    /// fmi2Reset, fmi2FreeInstance, fmi2SetDebugLogging, FMU state functions.
    Manage,
    /// fmi2Get* of variable values, fmi2GetRealOutputDerivatives, fmi2GetDirectionalDerivative.
    Get,
    /// fmi2Set* of variable values, fmi2SetRealInputDerivatives.
    Set,
    /// fmi2DoStep.
    DoStep,
    /// fmi2Get*Status.
    Status,
    /// fmi2CancelStep (no step is ever in progress, so never allowed).
    Cancel,
}

impl Call {
    const fn allowed_states(self) -> u8 {
        use State::*;
        let any_after_init = InitializationMode.bit()
            | StepComplete.bit()
            | StepFailed.bit()
            | Terminated.bit()
            | Error.bit();
        match self {
            Call::Setup => Instantiated.bit(),
            Call::ExitInitialization => InitializationMode.bit(),
            Call::Terminate => StepComplete.bit() | StepFailed.bit(),
            Call::Manage => Instantiated.bit() | any_after_init,
            Call::Get => any_after_init,
            Call::Set => Instantiated.bit() | InitializationMode.bit() | StepComplete.bit(),
            Call::DoStep => StepComplete.bit(),
            Call::Status => StepComplete.bit() | StepFailed.bit() | Terminated.bit(),
            Call::Cancel => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn do_step_only_after_initialisation() {
        assert!(!State::Instantiated.allows(Call::DoStep));
        assert!(!State::InitializationMode.allows(Call::DoStep));
        assert!(State::StepComplete.allows(Call::DoStep));
        assert!(!State::Error.allows(Call::DoStep));
        assert!(!State::Terminated.allows(Call::DoStep));
    }

    #[test]
    fn reset_allowed_everywhere_but_nothing_else_after_error() {
        for s in [
            State::Instantiated,
            State::StepComplete,
            State::Error,
            State::Terminated,
        ] {
            assert!(s.allows(Call::Manage));
        }
        assert!(State::Error.allows(Call::Get));
        assert!(!State::Error.allows(Call::Set));
        assert!(!State::Instantiated.allows(Call::Get));
    }
}
