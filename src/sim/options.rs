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
