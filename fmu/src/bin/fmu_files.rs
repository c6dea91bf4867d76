//! Writes the files of the FMUs beside their binary: `fmu_files DIR` makes
//! DIR/HopperActuator/ and DIR/HopperActuatorForce/, each with modelDescription.xml and
//! documentation/index.html (launch_scripts/build_fmu.sh adds the binary and zips them).

use std::path::PathBuf;

use hopper_actuator_fmu::description::{markdown_table, model_description};
use hopper_actuator_fmu::variables::Variant;

fn main() -> std::io::Result<()> {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: fmu_files DIR");
        std::process::exit(2);
    };
    for variant in Variant::ALL {
        let root = dir.join(variant.model_identifier());
        std::fs::create_dir_all(root.join("documentation"))?;
        std::fs::write(
            root.join("modelDescription.xml"),
            model_description(variant),
        )?;
        let doc = format!(
            "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{id}</title></head><body>\n\
             <h1>{id}</h1>\n<p>The hydraulic servo actuator with a miniature gas accumulator of \
             hopper_actuator (after \"Work Amplification of the Hydraulic Servo Actuator with a \
             Miniature Accumulator\"), as an FMI 3.0 co-simulation FMU. Variant 1 \
             (HopperActuator): the actuator pushing its load, input the valve opening u. \
             Variant 2 (HopperActuatorForce): the actuator as a force element, inputs u and \
             the piston's position x and velocity v, held over each communication step; \
             output the piston force. The fidelity.*.enabled switches (structural \
             parameters, both variants) select the compressible model, with the chamber \
             pressures as states. All values in SI units. See the project's docs/fmu.md, \
             section \"The actuator as an FMU\".</p>\n<h2>Variables</h2>\n<pre>\n{table}</pre>\n\
             </body></html>\n",
            id = variant.model_identifier(),
            table = markdown_table().replace('&', "&amp;").replace('<', "&lt;")
        );
        std::fs::write(root.join("documentation").join("index.html"), doc)?;
    }
    Ok(())
}
