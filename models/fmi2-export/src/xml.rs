//! Renders `modelDescription.xml` from a [`ModelDescription`].

use crate::description::{Causality, ModelDescription, Variability, Variable, VariableKind};
use crate::types::LOG_CATEGORIES;
use std::fmt::Write;

/// The complete modelDescription.xml of the model.
pub fn render(model: &ModelDescription) -> String {
    render_with_guid(model, &model.guid())
}

/// The XML with an empty GUID: the input of the GUID hash.
pub(crate) fn render_without_guid(model: &ModelDescription) -> String {
    render_with_guid(model, "")
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Shortest decimal that reads back as the same f64.
fn real(x: f64) -> String {
    format!("{x:?}")
}

/// The document, section by section in the schema's order.
fn render_with_guid(model: &ModelDescription, guid: &str) -> String {
    let mut out = String::new();
    header(&mut out, model, guid);
    unit_definitions(&mut out, model);
    log_categories(&mut out);
    let _ = writeln!(
        out,
        r#"  <DefaultExperiment startTime="0.0" stopTime="{}" stepSize="{}"/>"#,
        real(model.default_stop_time),
        real(model.control_step)
    );
    let _ = writeln!(out, "  <ModelVariables>");
    for (vr, var) in model.variables.iter().enumerate() {
        scalar_variable(&mut out, vr, var);
    }
    let _ = writeln!(out, "  </ModelVariables>");
    model_structure(&mut out, model);
    let _ = writeln!(out, "</fmiModelDescription>");
    out
}

/// The XML declaration, the root element's attributes and the CoSimulation capabilities.
fn header(out: &mut String, model: &ModelDescription, guid: &str) {
    let id = model.model_identifier;
    let state = model.can_get_and_set_state;
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" version="{}" generationTool="fmi2-export (Rust)" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        escape(model.model_name),
        escape(guid),
        escape(model.description),
        escape(model.version),
    );
    let _ = writeln!(
        out,
        r#"  <CoSimulation modelIdentifier="{id}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="{state}" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
}

/// UnitDefinitions: every unit the real variables name, sorted, once (omitted when none).
fn unit_definitions(out: &mut String, model: &ModelDescription) {
    let mut units: Vec<&str> = model
        .variables
        .iter()
        .filter_map(|v| match v.kind {
            VariableKind::Real { unit, .. } => unit,
            _ => None,
        })
        .collect();
    units.sort_unstable();
    units.dedup();
    if units.is_empty() {
        return;
    }
    let _ = writeln!(out, "  <UnitDefinitions>");
    for unit in units {
        let _ = writeln!(out, r#"    <Unit name="{}"/>"#, escape(unit));
    }
    let _ = writeln!(out, "  </UnitDefinitions>");
}

/// LogCategories: the categories the layer logs under.
fn log_categories(out: &mut String) {
    let _ = writeln!(out, "  <LogCategories>");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            out,
            r#"    <Category name="{name}" description="{description}"/>"#
        );
    }
    let _ = writeln!(out, "  </LogCategories>");
}

/// One ScalarVariable with value reference `vr`.
fn scalar_variable(out: &mut String, vr: usize, var: &Variable) {
    let causality = match var.causality {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    };
    let variability = match var.variability {
        Variability::Fixed => "fixed",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    };
    // Parameters are exact; inputs carry a start value; outputs and locals are calculated.
    let initial = match var.causality {
        Causality::Parameter => r#" initial="exact""#,
        Causality::Input => "",
        Causality::Output | Causality::Local => r#" initial="calculated""#,
    };
    let _ = writeln!(
        out,
        r#"    <ScalarVariable name="{}" valueReference="{vr}" description="{}" causality="{causality}" variability="{variability}"{initial}>"#,
        escape(var.name),
        escape(var.description)
    );
    let _ = writeln!(out, "      {}", type_element(var));
    let _ = writeln!(out, "    </ScalarVariable>");
}

/// The variable's type element; only settable variables (parameters, inputs) carry a start value.
fn type_element(var: &Variable) -> String {
    let start = var.is_settable();
    match &var.kind {
        VariableKind::Real {
            start: s,
            min,
            max,
            unit,
        } => {
            let mut attrs = String::new();
            if let Some(u) = unit {
                let _ = write!(attrs, r#" unit="{}""#, escape(u));
            }
            if let Some(m) = min {
                let _ = write!(attrs, r#" min="{}""#, real(*m));
            }
            if let Some(m) = max {
                let _ = write!(attrs, r#" max="{}""#, real(*m));
            }
            if start {
                let _ = write!(attrs, r#" start="{}""#, real(*s));
            }
            format!("<Real{attrs}/>")
        }
        VariableKind::Integer { start: s } if start => format!(r#"<Integer start="{s}"/>"#),
        VariableKind::Integer { .. } => "<Integer/>".to_string(),
        VariableKind::Boolean { start: s } if start => format!(r#"<Boolean start="{s}"/>"#),
        VariableKind::Boolean { .. } => "<Boolean/>".to_string(),
    }
}

/// ModelStructure: the outputs (1-based indices into ModelVariables), which are also the initial unknowns.
fn model_structure(out: &mut String, model: &ModelDescription) {
    let _ = writeln!(out, "  <ModelStructure>");
    let outputs: Vec<usize> = model
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for section in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(out, "    <{section}>");
        for index in &outputs {
            let _ = writeln!(out, r#"      <Unknown index="{index}"/>"#);
        }
        let _ = writeln!(out, "    </{section}>");
    }
    let _ = writeln!(out, "  </ModelStructure>");
}
