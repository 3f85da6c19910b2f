//! The one description of a model's variables, from which both the XML and the code work.

/// FMI 2.0 causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the host before initialisation.
    Parameter,
    /// Set by the host between steps.
    Input,
    /// Computed by the model, read by the host.
    Output,
    /// Computed by the model, not part of the interface (readable for inspection).
    Local,
}

/// FMI 2.0 variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialisation.
    Fixed,
    /// Changes only at communication points.
    Discrete,
    /// May change continuously.
    Continuous,
}

/// The type of a variable, with its start value and declared range.
#[derive(Clone, Debug, PartialEq)]
pub enum VariableKind {
    /// fmi2Real with an optional range and unit.
    Real {
        /// Start value (used for parameters and inputs; outputs are calculated).
        start: f64,
        /// Declared minimum.
        min: Option<f64>,
        /// Declared maximum.
        max: Option<f64>,
        /// Unit name, declared in UnitDefinitions.
        unit: Option<&'static str>,
    },
    /// fmi2Integer.
    Integer {
        /// Start value.
        start: i32,
    },
    /// fmi2Boolean.
    Boolean {
        /// Start value.
        start: bool,
    },
}

/// One model variable; its value reference is its index in [`ModelDescription::variables`].
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Name as a control engineer reads it.
    pub name: &'static str,
    /// One-line meaning, with the unit.
    pub description: &'static str,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Type, start and range.
    pub kind: VariableKind,
}

impl Variable {
    fn new(
        name: &'static str,
        description: &'static str,
        causality: Causality,
        variability: Variability,
        kind: VariableKind,
    ) -> Self {
        Self {
            name,
            description,
            causality,
            variability,
            kind,
        }
    }

    /// A continuous real input in [min, max].
    pub fn real_input(
        name: &'static str,
        description: &'static str,
        min: f64,
        max: f64,
        unit: Option<&'static str>,
    ) -> Self {
        let kind = VariableKind::Real {
            start: 0.0,
            min: Some(min),
            max: Some(max),
            unit,
        };
        Self::new(
            name,
            description,
            Causality::Input,
            Variability::Continuous,
            kind,
        )
    }

    /// A continuous real output.
    pub fn real_output(
        name: &'static str,
        description: &'static str,
        unit: Option<&'static str>,
    ) -> Self {
        let kind = VariableKind::Real {
            start: 0.0,
            min: None,
            max: None,
            unit,
        };
        Self::new(
            name,
            description,
            Causality::Output,
            Variability::Continuous,
            kind,
        )
    }

    /// A discrete boolean output.
    pub fn boolean_output(name: &'static str, description: &'static str) -> Self {
        let kind = VariableKind::Boolean { start: false };
        Self::new(
            name,
            description,
            Causality::Output,
            Variability::Discrete,
            kind,
        )
    }

    /// A fixed integer parameter.
    pub fn integer_parameter(name: &'static str, description: &'static str, start: i32) -> Self {
        let kind = VariableKind::Integer { start };
        Self::new(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            kind,
        )
    }

    /// A fixed real parameter with a range.
    pub fn real_parameter(
        name: &'static str,
        description: &'static str,
        start: f64,
        min: f64,
        max: f64,
    ) -> Self {
        let kind = VariableKind::Real {
            start,
            min: Some(min),
            max: Some(max),
            unit: None,
        };
        Self::new(
            name,
            description,
            Causality::Parameter,
            Variability::Fixed,
            kind,
        )
    }

    /// Whether the host may set this variable (parameters and inputs).
    pub fn is_settable(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }
}

/// Everything the layer and the XML need to know about a model.
#[derive(Clone, Debug)]
pub struct ModelDescription {
    /// modelName.
    pub model_name: &'static str,
    /// modelIdentifier: the name of the shared library and the symbol prefix.
    pub model_identifier: &'static str,
    /// One-paragraph description.
    pub description: &'static str,
    /// The model's version.
    pub version: &'static str,
    /// Length of one control step in seconds; communication steps are whole multiples of it.
    pub control_step: f64,
    /// DefaultExperiment stopTime (one episode).
    pub default_stop_time: f64,
    /// Whether fmi2GetFMUstate / fmi2SetFMUstate are supported.
    pub can_get_and_set_state: bool,
    /// Variables; the value reference of each is its index.
    pub variables: Vec<Variable>,
}

impl ModelDescription {
    /// The GUID: a hash of everything the XML says except the GUID itself.
    pub fn guid(&self) -> String {
        let digest = fnv1a64(crate::xml::render_without_guid(self).as_bytes());
        format!("{{{:016x}-{}}}", digest, self.model_identifier)
    }

    /// The variable with this value reference, if any.
    pub fn variable(&self, vr: u32) -> Option<&Variable> {
        self.variables.get(vr as usize)
    }

    /// The value reference of the variable named `name`.
    pub fn value_reference(&self, name: &str) -> Option<u32> {
        self.variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| i as u32)
    }
}

/// FNV-1a, 64 bit: a stable, dependency-free content hash for the GUID.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
