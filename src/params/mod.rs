//! Every setting of the model and the node: the plain parameter structs of the paper's
//! actuator ([`actuator`], Table II as defaults) and of the effects beyond it
//! ([`fidelity`]) and of the leg ([`leg`]), the one parameter table with each name, unit, range and default
//! ([`table`]; the node, `--params-file`, `-p` and the docs read it).

pub mod actuator;
pub mod fidelity;
pub mod leg;
pub mod table;
