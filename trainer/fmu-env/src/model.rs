//! What the environment needs from `modelDescription.xml`, read the same way for FMI 2.0 and 3.0.
//!
//! The `fmi` crate parses the description too (it needs it to instantiate), but its FMI 2.0 schema
//! drops the `min`/`max` of `Real` variables, which the action scaling needs; this reader keeps them
//! and also resolves them through `declaredType`.

use roxmltree::{Document, Node};

use crate::EnvError;

/// Major FMI version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// Causality of a variable (FMI 2.0 and 3.0 share these names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `calculatedParameter`.
    CalculatedParameter,
    /// `structuralParameter` (FMI 3.0).
    StructuralParameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local` (the default).
    Local,
    /// `independent` (time).
    Independent,
}

/// Type of a variable (of each element, for an array), as far as the environment can read or set it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Real,
    /// FMI 3.0 `Float32`.
    Float32,
    /// FMI 3.0 `Int8`.
    Int8,
    /// FMI 3.0 `Int16`.
    Int16,
    /// FMI 2.0 `Integer`, FMI 3.0 `Int32`.
    Int32,
    /// FMI 3.0 `Int64`.
    Int64,
    /// FMI 3.0 `UInt8`.
    UInt8,
    /// FMI 3.0 `UInt16`.
    UInt16,
    /// FMI 3.0 `UInt32`.
    UInt32,
    /// FMI 3.0 `UInt64`.
    UInt64,
    /// `Boolean`.
    Boolean,
    /// Any other type (String, Enumeration, Binary, Clock, ...): listed, not bound.
    Other(String),
}

impl VarType {
    /// Whether values of this type can be observed (read as a number): the floats and integers.
    pub fn is_number(&self) -> bool {
        !matches!(self, VarType::Boolean | VarType::Other(_))
    }

    /// Whether an input of this type can be an action: `Real`/`Float64` and `Float32`.
    pub fn is_float(&self) -> bool {
        matches!(self, VarType::Real | VarType::Float32)
    }
}

/// One model variable.
#[derive(Debug, Clone)]
pub struct Variable {
    /// Its unique name.
    pub name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// Its causality.
    pub causality: Causality,
    /// Its type (of each element, for an array).
    pub var_type: VarType,
    /// The type as the model description writes it, with the array dimensions: `Real`, `Float64[2]`.
    pub type_name: String,
    /// `None` for a scalar; for an FMI 3.0 array its dimensions (`None`: a size that could not be read).
    pub dimensions: Option<Vec<Option<usize>>>,
    /// Declared minimum (own attribute, else from its declared type).
    pub min: Option<f64>,
    /// Declared maximum (own attribute, else from its declared type).
    pub max: Option<f64>,
    /// Start value as written in the XML.
    pub start: Option<String>,
}

/// Which FMI interface an environment drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceKind {
    /// Co-simulation: the FMU integrates itself over a communication step (`fmi2DoStep`).
    CoSimulation,
    /// Model Exchange: the host integrates the FMU's continuous states with an ODE solver.
    ModelExchange,
}

impl InterfaceKind {
    /// The binding's name for it.
    pub fn key(self) -> &'static str {
        match self {
            InterfaceKind::CoSimulation => "co-simulation",
            InterfaceKind::ModelExchange => "model-exchange",
        }
    }
}

impl std::fmt::Display for InterfaceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            InterfaceKind::CoSimulation => "CoSimulation",
            InterfaceKind::ModelExchange => "ModelExchange",
        })
    }
}

/// One interface element (`<CoSimulation>` or `<ModelExchange>`) of a model description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interface {
    /// Which one.
    pub kind: InterfaceKind,
    /// `modelIdentifier`: the shared library's name.
    pub model_identifier: String,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub only_one_instance: bool,
}

/// `DefaultExperiment` of the model description.
#[derive(Debug, Clone, Copy, Default)]
pub struct DefaultExperiment {
    /// `startTime`.
    pub start_time: Option<f64>,
    /// `stopTime`.
    pub stop_time: Option<f64>,
    /// `stepSize`.
    pub step_size: Option<f64>,
}

/// The parts of a model description that the environment uses.
#[derive(Debug, Clone)]
pub struct ModelInfo {
    /// Major FMI version.
    pub fmi_version: FmiVersion,
    /// `fmiVersion` as written.
    pub fmi_version_string: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid` (FMI 2.0) or `instantiationToken` (FMI 3.0).
    pub guid: String,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// The interfaces it offers: co-simulation first, then model exchange (at least one).
    pub interfaces: Vec<Interface>,
    /// `numberOfEventIndicators` (FMI 2.0) or the `<EventIndicator>` count (FMI 3.0).
    pub event_indicators: usize,
    /// Continuous states: the `<Derivatives>` (FMI 2.0) / `<ContinuousStateDerivative>` count.
    pub continuous_states: usize,
    /// `DefaultExperiment`.
    pub default_experiment: DefaultExperiment,
    /// All variables, in declaration order.
    pub variables: Vec<Variable>,
}

impl ModelInfo {
    /// Reads a model description; errors name what is missing or wrong.
    pub fn parse(xml: &str) -> Result<ModelInfo, EnvError> {
        let malformed = EnvError::MalformedModelDescription;
        let doc = Document::parse(xml).map_err(|e| malformed(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(malformed(format!(
                "the root element is <{}>, not <fmiModelDescription>",
                root.tag_name().name()
            )));
        }
        let fmi_version_string = required_attribute(root, "fmiVersion")?.to_owned();
        let fmi_version = match fmi_version_string.split('.').next() {
            Some("2") => FmiVersion::V2,
            Some("3") => FmiVersion::V3,
            _ => return Err(EnvError::UnsupportedFmiVersion(fmi_version_string)),
        };
        let guid_attribute = match fmi_version {
            FmiVersion::V2 => "guid",
            FmiVersion::V3 => "instantiationToken",
        };
        let interfaces = read_interfaces(root)?;
        let (event_indicators, continuous_states) = count_model_structure(fmi_version, root)?;
        let default_experiment = child(root, "DefaultExperiment")
            .map(|node| -> Result<DefaultExperiment, EnvError> {
                Ok(DefaultExperiment {
                    start_time: number_attribute(node, "startTime")?,
                    stop_time: number_attribute(node, "stopTime")?,
                    step_size: number_attribute(node, "stepSize")?,
                })
            })
            .transpose()?
            .unwrap_or_default();
        let type_definitions = child(root, "TypeDefinitions");
        let variables = match child(root, "ModelVariables") {
            Some(list) => list
                .children()
                .filter(Node::is_element)
                .map(|node| read_variable(fmi_version, node, type_definitions))
                .collect::<Result<Vec<_>, _>>()?,
            None => Vec::new(),
        };
        let variables = resolve_dimensions(variables);
        Ok(ModelInfo {
            fmi_version,
            fmi_version_string,
            model_name: required_attribute(root, "modelName")?.to_owned(),
            guid: required_attribute(root, guid_attribute)?.to_owned(),
            generation_tool: root.attribute("generationTool").map(str::to_owned),
            interfaces,
            event_indicators,
            continuous_states,
            default_experiment,
            variables,
        })
    }

    /// The interface of kind `kind`, if the FMU offers it.
    pub fn interface(&self, kind: InterfaceKind) -> Option<&Interface> {
        self.interfaces.iter().find(|i| i.kind == kind)
    }

    /// The interface used unless a binding chooses: co-simulation where offered, else model exchange.
    pub fn default_interface(&self) -> &Interface {
        &self.interfaces[0]
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// `<CoSimulation>` then `<ModelExchange>`, whichever the description has (one at least).
fn read_interfaces(root: Node) -> Result<Vec<Interface>, EnvError> {
    let mut interfaces = Vec::new();
    for (tag, kind) in [
        ("CoSimulation", InterfaceKind::CoSimulation),
        ("ModelExchange", InterfaceKind::ModelExchange),
    ] {
        if let Some(node) = child(root, tag) {
            interfaces.push(Interface {
                kind,
                model_identifier: required_attribute(node, "modelIdentifier")?.to_owned(),
                only_one_instance: node.attribute("canBeInstantiatedOnlyOncePerProcess")
                    == Some("true"),
            });
        }
    }
    if interfaces.is_empty() {
        return Err(EnvError::NoInterface);
    }
    Ok(interfaces)
}

/// (event indicators, continuous states) as the description declares them.
fn count_model_structure(version: FmiVersion, root: Node) -> Result<(usize, usize), EnvError> {
    let structure = child(root, "ModelStructure");
    let count = |parent: Option<Node>, tag: &str| {
        parent.map_or(0, |p| {
            p.children()
                .filter(|n| n.is_element() && n.tag_name().name() == tag)
                .count()
        })
    };
    Ok(match version {
        FmiVersion::V2 => {
            let indicators = match root.attribute("numberOfEventIndicators") {
                Some(text) => text.trim().parse().map_err(|_| {
                    EnvError::MalformedModelDescription(format!(
                        "numberOfEventIndicators=\"{text}\" is not a count"
                    ))
                })?,
                None => 0,
            };
            let derivatives = structure.and_then(|s| child(s, "Derivatives"));
            (indicators, count(derivatives, "Unknown"))
        }
        FmiVersion::V3 => (
            count(structure, "EventIndicator"),
            count(structure, "ContinuousStateDerivative"),
        ),
    })
}

/// Reads a `<ScalarVariable>` (FMI 2.0) or a typed variable element such as `<Float64>` (FMI 3.0).
fn read_variable(
    version: FmiVersion,
    node: Node,
    type_definitions: Option<Node>,
) -> Result<(Variable, Vec<Dimension>), EnvError> {
    let typed = typed_element(version, node)?;
    let tag = typed.tag_name().name();
    let dimensions: Vec<Dimension> = typed
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "Dimension")
        .map(read_dimension)
        .collect::<Result<_, _>>()?;
    let declared = declared_type(version, typed, type_definitions);
    let range_attribute = |attribute: &str| -> Result<Option<f64>, EnvError> {
        match number_attribute(typed, attribute)? {
            Some(value) => Ok(Some(value)),
            None => declared.map_or(Ok(None), |d| number_attribute(d, attribute)),
        }
    };
    let variable = Variable {
        type_name: tag.to_owned(),
        dimensions: None,
        name: required_attribute(node, "name")?.to_owned(),
        value_reference: required_attribute(node, "valueReference")?
            .parse()
            .map_err(|e| EnvError::MalformedModelDescription(format!("valueReference: {e}")))?,
        causality: read_causality(node)?,
        var_type: var_type(version, tag),
        min: range_attribute("min")?,
        max: range_attribute("max")?,
        start: typed.attribute("start").map(str::to_owned),
    };
    Ok((variable, dimensions))
}

/// The element that carries a variable's type and range: FMI 2.0 puts them on a child element
/// (`<Real min=.. max=..>`), FMI 3.0 on the variable's node itself.
fn typed_element<'a, 'input>(
    version: FmiVersion,
    node: Node<'a, 'input>,
) -> Result<Node<'a, 'input>, EnvError> {
    match version {
        FmiVersion::V2 => node.children().find(Node::is_element).ok_or_else(|| {
            EnvError::MalformedModelDescription(format!(
                "ScalarVariable `{}` has no type element",
                node.attribute("name").unwrap_or("?")
            ))
        }),
        FmiVersion::V3 => Ok(node),
    }
}

/// The type a variable's typed element `tag` names in FMI `version`.
fn var_type(version: FmiVersion, tag: &str) -> VarType {
    match (version, tag) {
        (_, "Real") | (FmiVersion::V3, "Float64") => VarType::Real,
        (FmiVersion::V3, "Float32") => VarType::Float32,
        (FmiVersion::V3, "Int8") => VarType::Int8,
        (FmiVersion::V3, "Int16") => VarType::Int16,
        (FmiVersion::V2, "Integer") | (FmiVersion::V3, "Int32") => VarType::Int32,
        (FmiVersion::V3, "Int64") => VarType::Int64,
        (FmiVersion::V3, "UInt8") => VarType::UInt8,
        (FmiVersion::V3, "UInt16") => VarType::UInt16,
        (FmiVersion::V3, "UInt32") => VarType::UInt32,
        (FmiVersion::V3, "UInt64") => VarType::UInt64,
        (_, "Boolean") => VarType::Boolean,
        (_, other) => VarType::Other(other.to_owned()),
    }
}

/// The element of `TypeDefinitions` that the typed element's `declaredType` names (where the
/// range comes from when the variable gives none).
fn declared_type<'a, 'input>(
    version: FmiVersion,
    typed: Node,
    type_definitions: Option<Node<'a, 'input>>,
) -> Option<Node<'a, 'input>> {
    let name = typed.attribute("declaredType")?;
    let definition = type_definitions?
        .children()
        .find(|d| d.is_element() && d.attribute("name") == Some(name))?;
    match version {
        FmiVersion::V2 => definition.children().find(Node::is_element),
        FmiVersion::V3 => Some(definition),
    }
}

/// An FMI 3.0 `<Dimension>`: a fixed size, or the structural parameter that holds it.
enum Dimension {
    Fixed(usize),
    Parameter(u32),
}

fn read_dimension(node: Node) -> Result<Dimension, EnvError> {
    let malformed = |what: &str| EnvError::MalformedModelDescription(format!("<Dimension> {what}"));
    match (node.attribute("start"), node.attribute("valueReference")) {
        (Some(start), _) => start
            .trim()
            .parse()
            .map(Dimension::Fixed)
            .map_err(|_| malformed(&format!("start=\"{start}\" is not a size"))),
        (None, Some(vr)) => {
            vr.trim().parse().map(Dimension::Parameter).map_err(|_| {
                malformed(&format!("valueReference=\"{vr}\" is not a value reference"))
            })
        }
        (None, None) => Err(malformed("has neither start nor valueReference")),
    }
}

/// The sizes of the arrays' dimensions (a structural parameter's size is its start value), shown in
/// their type names: `Float64[2,3]`, `Float64[?]` for a size that cannot be read.
fn resolve_dimensions(read: Vec<(Variable, Vec<Dimension>)>) -> Vec<Variable> {
    let starts: std::collections::HashMap<u32, Option<usize>> = read
        .iter()
        .map(|(v, _)| {
            let start = v.start.as_deref().and_then(|s| s.trim().parse().ok());
            (v.value_reference, start)
        })
        .collect();
    read.into_iter()
        .map(|(mut variable, dimensions)| {
            if dimensions.is_empty() {
                return variable;
            }
            let sizes: Vec<Option<usize>> = dimensions
                .iter()
                .map(|d| match d {
                    Dimension::Fixed(n) => Some(*n),
                    Dimension::Parameter(vr) => starts.get(vr).copied().flatten(),
                })
                .collect();
            let shown: Vec<String> = sizes
                .iter()
                .map(|s| s.map_or("?".to_owned(), |n| n.to_string()))
                .collect();
            variable.type_name = format!("{}[{}]", variable.type_name, shown.join(","));
            variable.dimensions = Some(sizes);
            variable
        })
        .collect()
}

impl Variable {
    /// Its number of elements: 1 for a scalar, the product of the dimensions for an array
    /// (`None` if one of them could not be read).
    pub fn elements(&self) -> Option<usize> {
        match &self.dimensions {
            None => Some(1),
            Some(sizes) => sizes.iter().try_fold(1usize, |n, s| n.checked_mul((*s)?)),
        }
    }
}

fn read_causality(node: Node) -> Result<Causality, EnvError> {
    Ok(match node.attribute("causality").unwrap_or("local") {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "structuralParameter" => Causality::StructuralParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        other => {
            return Err(EnvError::MalformedModelDescription(format!(
                "variable `{}` has unknown causality `{other}`",
                node.attribute("name").unwrap_or("?")
            )))
        }
    })
}

fn child<'a, 'input>(node: Node<'a, 'input>, name: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

fn required_attribute<'a>(node: Node<'a, '_>, name: &str) -> Result<&'a str, EnvError> {
    node.attribute(name).ok_or_else(|| {
        EnvError::MalformedModelDescription(format!(
            "<{}> has no `{name}` attribute",
            node.tag_name().name()
        ))
    })
}

fn number_attribute(node: Node, name: &str) -> Result<Option<f64>, EnvError> {
    node.attribute(name)
        .map(|text| {
            text.trim().parse::<f64>().map_err(|_| {
                EnvError::MalformedModelDescription(format!(
                    "<{}> attribute {name}=\"{text}\" is not a number",
                    node.tag_name().name()
                ))
            })
        })
        .transpose()
}

impl std::fmt::Display for Causality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::StructuralParameter => "structuralParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        })
    }
}

impl std::fmt::Display for VarType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VarType::Real => f.write_str("Real"),
            VarType::Float32 => f.write_str("Float32"),
            VarType::Int8 => f.write_str("Int8"),
            VarType::Int16 => f.write_str("Int16"),
            VarType::Int32 => f.write_str("Int32"),
            VarType::Int64 => f.write_str("Int64"),
            VarType::UInt8 => f.write_str("UInt8"),
            VarType::UInt16 => f.write_str("UInt16"),
            VarType::UInt32 => f.write_str("UInt32"),
            VarType::UInt64 => f.write_str("UInt64"),
            VarType::Boolean => f.write_str("Boolean"),
            VarType::Other(name) => f.write_str(name),
        }
    }
}
