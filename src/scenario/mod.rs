//! What a user runs on the engine ([`crate::sim`]), each built by [`build`] (the one entry
//! that checks settings and options and chooses the model): the paper's jump ([`jump`]), the jump
//! controller and the hopping leg ([`hop`], and [`hop_compressible`] on the compressible
//! leg), the optimal precharge and the Fig. 3 sweep ([`optimize`]), a live run under an
//! external valve command ([`live_run`]), the actuator behind the node as a trait
//! ([`actuator`]), and the named cases the docs' tables and the golden test run ([`cases`]).

pub mod actuator;
pub mod build;
pub mod cases;
pub mod hop;
mod hop_compressible;
pub mod jump;
pub mod live_run;
pub mod optimize;
pub mod safe_stop;
