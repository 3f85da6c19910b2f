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
    /// A real variable starting at 0 with no range and no unit.
    fn real(
        name: &'static str,
        description: &'static str,
        causality: Causality,
        start: f64,
    ) -> Self {
        let kind = VariableKind::Real {
            start,
            min: None,
            max: None,
            unit: None,
        };
        let variability = match causality {
            Causality::Parameter => Variability::Fixed,
            _ => Variability::Continuous,
        };
        Self {
            name,
            description,
            causality,
            variability,
            kind,
        }
    }

    /// A continuous real input (start 0); add a range with [`Variable::range`].
    pub fn real_input(name: &'static str, description: &'static str) -> Self {
        Self::real(name, description, Causality::Input, 0.0)
    }

    /// A continuous real output.
    pub fn real_output(name: &'static str, description: &'static str) -> Self {
        Self::real(name, description, Causality::Output, 0.0)
    }

    /// A fixed real parameter starting at `start`.
    pub fn real_parameter(name: &'static str, description: &'static str, start: f64) -> Self {
        Self::real(name, description, Causality::Parameter, start)
    }

    /// A fixed integer parameter.
    pub fn integer_parameter(name: &'static str, description: &'static str, start: i32) -> Self {
        Self {
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            kind: VariableKind::Integer { start },
            ..Self::real_output(name, description)
        }
    }

    /// A discrete boolean output.
    pub fn boolean_output(name: &'static str, description: &'static str) -> Self {
        Self {
            variability: Variability::Discrete,
            kind: VariableKind::Boolean { start: false },
            ..Self::real_output(name, description)
        }
    }

    /// This real variable with the declared range [min, max] (panics on another type).
    pub fn range(mut self, low: f64, high: f64) -> Self {
        match &mut self.kind {
            VariableKind::Real { min, max, .. } => (*min, *max) = (Some(low), Some(high)),
            _ => panic!("'{}': only a real variable has a range", self.name),
        }
        self
    }

    /// This real variable with a unit, declared in UnitDefinitions (panics on another type).
    pub fn unit(mut self, name: &'static str) -> Self {
        match &mut self.kind {
            VariableKind::Real { unit, .. } => *unit = Some(name),
            _ => panic!("'{}': only a real variable has a unit", self.name),
        }
        self
    }

    /// This variable, changing only at communication points.
    pub fn discrete(self) -> Self {
        Self {
            variability: Variability::Discrete,
            ..self
        }
    }

    /// This variable as a local: computed by the model, readable, not part of the interface.
    pub fn local(self) -> Self {
        Self {
            causality: Causality::Local,
            ..self
        }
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
}

/// FNV-1a, 64 bit: a stable, dependency-free content hash for the GUID.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Declares a model's variables once: their value references, numbered in declaration order, and
/// the list that [`ModelDescription::variables`] holds, so that adding a variable is one line.
///
/// Each entry is `NAME: variable;` or, for consecutive references, `NAME: [variable, ...];`
/// (NAME is then the first of the group); `NAME[LEN]: [...]` also checks at compile time that
/// the group has LEN variables, for groups the code fills from arrays. The variables are
/// expressions evaluated in a module inside the caller's, which sees the caller's items. The
/// macro makes that module with one `u32` constant per entry, `COUNT` and `variables()`:
///
/// ```
/// use fmi2_export::Variable;
///
/// const MAX_TORQUE: f64 = 2.0;
///
/// fmi2_export::variables! {
///     /// Value references of the example's variables.
///     pub mod vr;
///     /// Input: torque command.
///     TORQUE: Variable::real_input("torque", "Torque [N.m]").range(-MAX_TORQUE, MAX_TORQUE);
///     /// Outputs: the two joint angles (consecutive references).
///     ANGLES[2]: [
///         Variable::real_output("hip", "Hip angle [rad]").unit("rad"),
///         Variable::real_output("knee", "Knee angle [rad]").unit("rad"),
///     ];
///     /// Parameter: seed.
///     SEED: Variable::integer_parameter("seed", "Seed of the initial state", 0);
/// }
///
/// fn main() {
///     assert_eq!((vr::TORQUE, vr::ANGLES, vr::SEED, vr::COUNT), (0, 1, 3, 4));
///     let names: Vec<_> = vr::variables().iter().map(|v| v.name).collect();
///     assert_eq!(names, ["torque", "hip", "knee", "seed"]);
/// }
/// ```
#[macro_export]
macro_rules! variables {
    ($(#[$doc:meta])* $vis:vis mod $module:ident; $($entries:tt)*) => {
        $(#[$doc])*
        $vis mod $module {
            #[allow(unused_imports)]
            use super::*;
            $crate::__variables!(@at 0; []; $($entries)*);
        }
    };
}

/// The steps of [`variables!`]: one entry at a time, the next value reference in `$at`, the
/// variables so far in `[...]`.
#[doc(hidden)]
#[macro_export]
macro_rules! __variables {
    (@at $at:expr; [$($done:expr,)*];) => {
        /// The number of variables.
        pub const COUNT: u32 = $at;

        /// The variables, each at the index of its value reference.
        pub fn variables() -> ::std::vec::Vec<$crate::Variable> {
            ::std::vec![$($done),*]
        }
    };
    (@at $at:expr; [$($done:expr,)*];
     $(#[$doc:meta])* $name:ident[$len:expr]: [$($variable:expr),+ $(,)?]; $($rest:tt)*) => {
        const _: () = assert!(
            [$(stringify!($variable)),+].len() == $len,
            concat!("the group ", stringify!($name), " must have ", stringify!($len), " variables")
        );
        $crate::__variables!(@at $at; [$($done,)*]; $(#[$doc])* $name: [$($variable),+]; $($rest)*);
    };
    (@at $at:expr; [$($done:expr,)*];
     $(#[$doc:meta])* $name:ident: [$($variable:expr),+ $(,)?]; $($rest:tt)*) => {
        $(#[$doc])*
        pub const $name: u32 = $at;
        $crate::__variables!(
            @at $name + [$(stringify!($variable)),+].len() as u32;
            [$($done,)* $($variable,)+];
            $($rest)*
        );
    };
    (@at $at:expr; [$($done:expr,)*]; $(#[$doc:meta])* $name:ident: $variable:expr; $($rest:tt)*) => {
        $crate::__variables!(@at $at; [$($done,)*]; $(#[$doc])* $name: [$variable]; $($rest)*);
    };
}
