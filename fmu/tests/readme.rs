//! The table of the FMU's variables in docs/fmu.md is the code's: rendered from the same
//! variable list as modelDescription.xml (and so from the parameter table), between
//! `<!-- fmu variables start -->` and `<!-- fmu variables end -->`.
//! `UPDATE_README=1 cargo test --release -p hopper_actuator_fmu --test readme` rewrites it.

use hopper_actuator_fmu::description::markdown_table;

#[test]
fn fmu_page_lists_the_fmus_variables_as_the_code_has_them() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/fmu.md");
    let readme = std::fs::read_to_string(path).unwrap();
    let (start, end) = (
        "<!-- fmu variables start -->\n",
        "<!-- fmu variables end -->",
    );
    assert_eq!(
        readme.matches(start).count(),
        1,
        "docs/fmu.md: one `{}`",
        start.trim()
    );
    let a = readme.find(start).expect("start marker") + start.len();
    let b = a + readme[a..].find(end).expect("end marker");
    let table = markdown_table();
    if readme[a..b] == table {
        return;
    }
    if std::env::var_os("UPDATE_README").is_some() {
        let mut new = readme.clone();
        new.replace_range(a..b, &table);
        std::fs::write(path, new).unwrap();
        eprintln!("docs/fmu.md: rewrote `fmu variables`");
    } else {
        panic!(
            "`fmu variables` in docs/fmu.md differs from the code:\n{}\n-- should be --\n{table}\n\
             Rewrite it with `UPDATE_README=1 cargo test --release -p hopper_actuator_fmu --test readme`.",
            &readme[a..b]
        );
    }
}

#[test]
fn model_description_units_and_ranges_are_the_parameter_tables() {
    use hopper_actuator::params::table::spec;
    use hopper_actuator_fmu::variables::{variables, Role, Variant};
    for variant in Variant::ALL {
        let xml = hopper_actuator_fmu::description::model_description(variant);
        for v in variables(variant) {
            if let Role::Param(p) = v.role {
                let s = spec(&v.name).unwrap();
                assert_eq!((v.unit, v.min, v.max), (s.unit, s.min, s.max), "{}", v.name);
                assert!(xml.contains(&format!("name=\"{}\"", p.name)), "{}", p.name);
            }
        }
    }
    // Every physical setting is a parameter of variant 1.
    let load = variables(Variant::Load);
    for name in [
        "supply_pressure",
        "accumulator.volume",
        "accumulator.enabled",
        "fidelity.compressibility.enabled",
        "load.mass",
        "cylinder.stroke",
    ] {
        assert!(load.iter().any(|v| v.name == name), "{name}");
    }
}
