//! How to run a simulation: tolerances, sampling, limits.

/// How to run the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Relative tolerance of the paper model's DOP853 stepper; absolute tolerances follow
    /// from it and the problem's scales.
    pub rtol: f64,
    /// Relative tolerance of the compressible model's RODAS3 stepper (any `fidelity.*`
    /// effect on). Third order, so it reaches the same accuracy at a looser value: at 1e-7
    /// the 40 mL jump is within 3e-7 m/s of an rtol 1e-10 run and its energy balance
    /// closes to 3e-8 of the supply, in under 1 ms.
    pub stiff_rtol: f64,
    /// Trace sample rate (Hz); `None` records no trace.
    pub sample_rate: Option<f64>,
    /// Normalised valve opening u in (0, 1], held from t = 0.
    pub valve_opening: f64,
    /// Give up if the load has not left by this time (s).
    pub max_time: f64,
    /// Largest step of the compressible model's RODAS3 (s).
    pub max_step: f64,
    /// Largest step of the paper model's DOP853 (s). Its own steps at rtol 1e-10 are
    /// about 9 ms in the paper jump; the bound keeps a flight's or a landing's events
    /// within a few steps of each other.
    pub paper_max_step: f64,
    /// Track the peaks (pressures, power, oil held, landing force) on the interpolant.
    /// `false` leaves them at their values at t = 0 and saves about a quarter of a paper
    /// jump, for the sweeps and optimisers that read only takeoffs, apexes and energies
    /// ([`crate::scenario::jump::simulate`], [`crate::scenario::hop::simulate_hops`]).
    pub peaks: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            rtol: 1e-10,
            stiff_rtol: 1e-7,
            sample_rate: None,
            valve_opening: 1.0,
            max_time: 10.0,
            max_step: 5e-3,
            paper_max_step: 2e-2,
            peaks: true,
        }
    }
}

impl SimOptions {
    pub fn with_rate(mut self, rate: f64) -> Self {
        self.sample_rate = Some(rate);
        self
    }
}

/// Why options (or a scenario's request) were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptionError {
    /// An option outside its allowed range (`allowed` as a person reads it).
    #[error("{name} must be in {allowed}, got {value}{unit}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        allowed: &'static str,
        /// " Hz" or "" (printed after the value).
        unit: &'static str,
    },
    /// A request the scenario cannot run (a target, a stop time, a search).
    #[error("{0}")]
    Scenario(String),
}

/// Each checked option: its name, value, the test and the allowed range as printed.
type Bound = (
    &'static str,
    f64,
    fn(f64) -> bool,
    &'static str,
    &'static str,
);

impl SimOptions {
    /// The one check of the options, made by [`crate::scenario::build::Build`] for every
    /// path (jump, hops, live run, FMU, optimisers).
    pub fn check(&self) -> Result<(), OptionError> {
        let tol = |x: f64| x > 0.0 && x < 1e-2;
        let mut bounds: Vec<Bound> = vec![
            (
                "valve opening",
                self.valve_opening,
                |u| u > 0.0 && u <= 1.0,
                "(0, 1]",
                "",
            ),
            ("rtol", self.rtol, tol, "(0, 1e-2)", ""),
            ("stiff_rtol", self.stiff_rtol, tol, "(0, 1e-2)", ""),
        ];
        if let Some(rate) = self.sample_rate {
            bounds.push((
                "sample rate",
                rate,
                |r| r > 0.0 && r <= 1e7,
                "(0, 10 MHz]",
                " Hz",
            ));
        }
        for (name, value, ok, allowed, unit) in bounds {
            if !(value.is_finite() && ok(value)) {
                return Err(OptionError::OutOfRange {
                    name,
                    value,
                    allowed,
                    unit,
                });
            }
        }
        Ok(())
    }
}
