//! The figures `hopper_sim plot` draws: the paper's from simulations, or those of the
//! jumps recorded in a bag ([`BagJumps`]).

use std::path::{Path, PathBuf};

use crate::output::plot;
use crate::params::leg::{LegParams, Orientation};
use crate::params::table::Settings;
use crate::scenario::hop::simulate_hops;
use crate::sim::leg::Target;
use crate::sim::options::SimOptions;

/// Figs. 3, 4, 6, 7, 8 ([`plot::paper_figures`]) and the 5-hop cycle ([`hop_cycle`])
/// into `out`; returns the files in that order.
pub fn simulated(
    s: &Settings,
    opts: &SimOptions,
    volume: Option<f64>,
    precharge: Option<f64>,
    fig3_volumes: &[f64],
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    let mut files = plot::paper_figures(&s.actuator, opts, volume, precharge, fig3_volumes, out)?;
    files.push(hop_cycle(s, opts, out)?);
    Ok(files)
}

/// Five max-effort hops of the leg mounted vertically, with the settings as they are
/// (fidelity included), sampled at 2 kHz, as `hop_cycle.png` in `out`.
pub fn hop_cycle(s: &Settings, opts: &SimOptions, out: &Path) -> Result<PathBuf, String> {
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..s.leg
    };
    let run = simulate_hops(
        &s.actuator,
        &leg,
        Target::MaxEffort,
        5,
        &opts.with_rate(2000.0),
    )
    .map_err(|e| format!("hop cycle: {e}"))?;
    let a = &s.actuator.accumulator;
    let acc = if a.enabled {
        format!(
            "{:.0} mL at {:.1} bar",
            a.volume * 1e6,
            a.precharge_pressure / 1e5
        )
    } else {
        "no accumulator".into()
    };
    let fidelity = if crate::scenario::build::LegModel::of(&s.actuator)
        == crate::scenario::build::LegModel::Compressible
    {
        "compressible model"
    } else {
        "paper fidelity"
    };
    let path = out.join("hop_cycle.png");
    plot::hop_figure(
        &path,
        &plot::HopSeries::from_run(format!("5 max-effort hops, {acc}, {fidelity}"), &run),
    )?;
    Ok(path)
}

/// Poses drawn over a hop in `leg_poses_jump<N>.png`.
#[cfg(feature = "ros")]
const LEG_POSES: usize = 16;

/// The jumps of a bag recorded from the node (at least one).
#[cfg(feature = "ros")]
pub struct BagJumps(Vec<crate::output::bag_jumps::RecordedJump>);

/// Without the `ros` feature no bag can be read: there are no values of this type.
#[cfg(not(feature = "ros"))]
pub enum BagJumps {}

#[cfg(feature = "ros")]
impl BagJumps {
    /// Reads the bag directory `bag`; an error when it holds no jump.
    pub fn read(bag: &Path) -> Result<Self, String> {
        use crate::output::bag_jumps::recorded_jumps;
        use crate::record::read::read_bag;
        let b = read_bag(bag).map_err(|e| e.to_string())?;
        let jumps = recorded_jumps(&b)?;
        if jumps.is_empty() {
            return Err(format!(
                "{}: no jumps recorded (no Pressures/Flows/PistonState messages)",
                bag.display()
            ));
        }
        Ok(BagJumps(jumps))
    }

    /// One line per jump: its label and sample count, and whether a JumpResult came.
    pub fn summary(&self) -> String {
        self.0
            .iter()
            .map(|j| {
                format!(
                    "{}: {} samples{}\n",
                    j.label(),
                    j.piston.len(),
                    if !j.results.is_empty() {
                        ""
                    } else {
                        ", no JumpResult"
                    }
                )
            })
            .collect()
    }

    /// Figs. 4, 6, 7, 8 of every jump, overlaid, and the hop cycle and the leg's poses over
    /// the first hop of each vertical-leg jump, into `out`. Fig. 4's valve limit is at `supply` (Pa), else the recorded
    /// supply pressure, else the settings'.
    pub fn figures(
        &self,
        s: &Settings,
        supply: Option<f64>,
        out: &Path,
    ) -> Result<Vec<PathBuf>, String> {
        use crate::model::valve::ServoValve;
        let jumps = &self.0;
        let supply = supply
            .or_else(|| jumps.iter().find_map(|j| j.supply_pressure()))
            .unwrap_or(s.actuator.supply_pressure);
        let series: Vec<_> = jumps.iter().map(|j| j.series()).collect();
        let mut files =
            plot::jump_figures(out, &series, &ServoValve::from(&s.actuator.valve), supply)?;
        for j in jumps {
            if let Some(h) = j.hop_series() {
                let path = out.join(format!("hop_cycle_jump{}.png", j.jump_id));
                plot::hop_figure(&path, &h)?;
                files.push(path);
                let path = out.join(format!("leg_poses_jump{}.png", j.jump_id));
                plot::leg_poses_figure(&path, &h, LEG_POSES)?;
                files.push(path);
            }
        }
        Ok(files)
    }
}

#[cfg(not(feature = "ros"))]
impl BagJumps {
    /// Always an error: reading the node's CDR messages needs the `ros` feature.
    pub fn read(bag: &Path) -> Result<Self, String> {
        Err(format!(
            "cannot plot {}: hopper_sim was built without the `ros` feature (CDR messages)",
            bag.display()
        ))
    }

    pub fn summary(&self) -> String {
        match *self {}
    }

    pub fn figures(
        &self,
        _s: &Settings,
        _supply: Option<f64>,
        _out: &Path,
    ) -> Result<Vec<PathBuf>, String> {
        match *self {}
    }
}
