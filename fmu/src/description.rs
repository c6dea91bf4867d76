//! modelDescription.xml and the table of the FMU's variables in docs/fmu.md, both from
//! [`crate::variables::variables`] (and so from the parameter table).

use std::fmt::Write;

use crate::variables::{variables, Causality, Type, Var, Variant};

/// SI base-unit exponents (kg, m, s, K) of every unit the variables use.
fn base_units(unit: &str) -> Option<[i32; 4]> {
    Some(match unit {
        "s" => [0, 0, 1, 0],
        "m" => [0, 1, 0, 0],
        "m/s" => [0, 1, -1, 0],
        "m/s^2" => [0, 1, -2, 0],
        "N" => [1, 1, -2, 0],
        "Pa" => [1, -1, -2, 0],
        "m^3" => [0, 3, 0, 0],
        "m^3/s" => [0, 3, -1, 0],
        "W" => [1, 2, -3, 0],
        "J" => [1, 2, -2, 0],
        "kg" => [1, 0, 0, 0],
        "N/(m/s)" => [1, 0, -1, 0],
        "K" => [0, 0, 0, 1],
        "Hz" => [0, 0, -1, 0],
        "m^3/(s*Pa)" => [-1, 4, 1, 0],
        _ => return None,
    })
}

/// Display units the tools may offer beside the SI unit: (name, factor) with
/// display = factor * value.
fn display_units(unit: &str) -> &'static [(&'static str, f64)] {
    match unit {
        "Pa" => &[("bar", 1e-5)],
        "m^3" => &[("mL", 1e6)],
        "m^3/s" => &[("L/min", 6e4)],
        "m" => &[("mm", 1e3)],
        _ => &[],
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number as the XML schema's xs:double reads it back exactly.
fn xs_double(x: f64) -> String {
    if x == f64::INFINITY {
        "INF".into()
    } else if x == f64::NEG_INFINITY {
        "-INF".into()
    } else {
        format!("{x:e}")
    }
}

fn causality_attrs(v: &Var) -> &'static str {
    match v.causality {
        Causality::Independent => r#"causality="independent" variability="continuous""#,
        Causality::Input => r#"causality="input" variability="continuous""#,
        // Booleans change at events only.
        Causality::Output if v.ty == Type::Boolean => {
            r#"causality="output" variability="discrete" initial="calculated""#
        }
        Causality::Output => r#"causality="output" variability="continuous" initial="calculated""#,
        Causality::Parameter => r#"causality="parameter" variability="fixed" initial="exact""#,
        Causality::Structural => {
            r#"causality="structuralParameter" variability="fixed" initial="exact""#
        }
    }
}

/// The `<UnitDefinitions>` of the variables' units, in first-use order.
fn unit_definitions(w: &mut String, vars: &[Var]) {
    let mut units: Vec<&str> = Vec::new();
    for v in vars {
        if !v.unit.is_empty() && !units.contains(&v.unit) {
            units.push(v.unit);
        }
    }
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in &units {
        let b = base_units(u).unwrap_or_else(|| panic!("no base units for '{u}'"));
        let mut attrs = String::new();
        for (k, e) in ["kg", "m", "s", "K"].iter().zip(b) {
            if e != 0 {
                let _ = write!(attrs, r#" {k}="{e}""#);
            }
        }
        let _ = writeln!(w, r#"    <Unit name="{}">"#, xml_escape(u));
        let _ = writeln!(w, r#"      <BaseUnit{attrs}/>"#);
        for (d, f) in display_units(u) {
            let _ = writeln!(
                w,
                r#"      <DisplayUnit name="{}" factor="{}"/>"#,
                xml_escape(d),
                xs_double(*f)
            );
        }
        let _ = writeln!(w, "    </Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
}

/// One variable's `<Float64 .../>` or `<Boolean .../>` element.
fn variable_element(v: &Var) -> String {
    let tag = match v.ty {
        Type::Float64 => "Float64",
        Type::Boolean => "Boolean",
    };
    let mut attrs = format!(
        r#"name="{}" valueReference="{}" {} description="{}""#,
        xml_escape(&v.name),
        v.vr,
        causality_attrs(v),
        xml_escape(&v.description)
    );
    if v.ty == Type::Float64 {
        if !v.unit.is_empty() {
            let _ = write!(attrs, r#" unit="{}""#, xml_escape(v.unit));
        }
        if v.min.is_finite() {
            let _ = write!(attrs, r#" min="{}""#, xs_double(v.min));
        }
        if v.max.is_finite() {
            let _ = write!(attrs, r#" max="{}""#, xs_double(v.max));
        }
    }
    if let Some(s) = v.start {
        let start = match v.ty {
            Type::Float64 => xs_double(s),
            Type::Boolean => (s != 0.0).to_string(),
        };
        let _ = write!(attrs, r#" start="{start}""#);
    }
    format!("<{tag} {attrs}/>")
}

/// The FMI 3.0 modelDescription.xml of `variant`.
pub fn model_description(variant: Variant) -> String {
    let vars = variables(variant);
    let (name, what) = match variant {
        Variant::Load => (
            "HopperActuator",
            "Hydraulic servo actuator with a miniature gas accumulator pushing its load \
             (variant 1: input the valve opening)",
        ),
        Variant::Force => (
            "HopperActuatorForce",
            "Hydraulic servo actuator with a miniature gas accumulator as a force element \
             (variant 2: inputs the valve opening and the piston's position and velocity)",
        ),
    };
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{}" description="{}" generationTool="hopper_actuator_fmu {}" variableNamingConvention="structured">"#,
        variant.token(),
        xml_escape(what),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false" maxOutputDerivativeOrder="0"/>"#,
        variant.model_identifier()
    );
    unit_definitions(w, &vars);
    let _ = writeln!(w, "  <LogCategories>");
    let _ = writeln!(
        w,
        r#"    <Category name="logStatusError" description="Refused calls and values, failed steps, with the reason"/>"#
    );
    if variant == Variant::Force {
        let _ = writeln!(
            w,
            r#"    <Category name="logStatusWarning" description="The input x clamped to an end stop (said once), with the tolerance"/>"#
        );
    }
    let _ = writeln!(
        w,
        r#"    <Category name="logEvents" description="Instantiation and the doStep timing at terminate (with debug logging on)"/>"#
    );
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="0" stopTime="0.15" stepSize="1e-3"/>"#
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for v in &vars {
        let _ = writeln!(w, "    {}", variable_element(v));
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    for v in vars.iter().filter(|v| v.causality == Causality::Output) {
        let _ = writeln!(w, r#"    <Output valueReference="{}"/>"#, v.vr);
    }
    for v in vars.iter().filter(|v| v.causality == Causality::Output) {
        let _ = writeln!(w, r#"    <InitialUnknown valueReference="{}"/>"#, v.vr);
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}

fn md_num(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// docs/fmu.md's table of both FMUs' variables.
pub fn markdown_table() -> String {
    let load = variables(Variant::Load);
    let force = variables(Variant::Force);
    let mut names: Vec<&Var> = load.iter().collect();
    for v in &force {
        if !load.iter().any(|l| l.name == v.name) {
            names.push(v);
        }
    }
    let mut out = String::from(
        "| variable | causality | type | unit | start | range | FMU | description |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for v in names {
        let in_load = load.iter().any(|l| l.name == v.name);
        let in_force = force.iter().any(|f| f.name == v.name);
        let which = match (in_load, in_force) {
            (true, true) => "1, 2",
            (true, false) => "1",
            _ => "2",
        };
        let causality = match v.causality {
            Causality::Independent => "independent",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Parameter => "parameter",
            Causality::Structural => "structural parameter",
        };
        let (ty, start, range) = match v.ty {
            Type::Float64 => (
                "Float64",
                v.start.map_or("-".into(), md_num),
                if v.min.is_finite() || v.max.is_finite() {
                    format!("{} .. {}", md_num(v.min), md_num(v.max))
                } else {
                    "-".into()
                },
            ),
            Type::Boolean => (
                "Boolean",
                v.start.map_or("-".into(), |s| (s != 0.0).to_string()),
                "-".into(),
            ),
        };
        let unit = if v.unit.is_empty() { "-" } else { v.unit };
        let _ = writeln!(
            out,
            "| `{}` | {causality} | {ty} | {unit} | {start} | {range} | {which} | {} |",
            v.name, v.description
        );
    }
    out
}
