//! `hopper_sim`: the physics core on the command line. Jumps, the optimal precharge, the
//! Fig. 3 sweep and the paper's figures, with SI units inside and units on every flag.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use hopper_actuator::config::{load_params_file, parse_param_value, ParamValue, Settings};
use hopper_actuator::jump::{simulate_with_baseline, JumpReport, Sample, SimOptions};
use hopper_actuator::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::plot;
use hopper_actuator::units::{parse_list, parse_quantity, parse_range, Dimension};

#[derive(Parser, Debug)]
#[command(
    name = "hopper_sim",
    version,
    about = "Hydraulic servo actuator with a miniature accumulator: jumps, the hopping leg, optimal precharge, sweeps and the paper's figures",
    long_about = "Quantities take an optional unit: pressures 92.3bar, 9.23MPa, 9.23e6 (Pa); volumes 40mL, 0.04L, 4e-5 (m^3); lengths 30mm, 0.03 (m); rates 10kHz. A bare number is SI."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Debug, Clone)]
struct ModelArgs {
    /// ROS 2 parameter file with the model settings (SI units), e.g. params/default.yaml
    #[arg(long, value_name = "FILE")]
    params_file: Option<PathBuf>,
    /// Supply pressure p_s (Pa; e.g. 210bar)
    #[arg(long, value_name = "PRESSURE", value_parser = pressure)]
    supply: Option<f64>,
    /// Load mass m (kg)
    #[arg(long, value_name = "KG", value_parser = mass)]
    mass: Option<f64>,
    /// Polytropic index n of the gas (1.0 isothermal .. 1.67)
    #[arg(long, value_name = "N", value_parser = ratio)]
    polytropic_index: Option<f64>,
    /// Relative tolerance of the paper model's integrator (DOPRI5)
    #[arg(long, value_name = "RTOL", default_value_t = 1e-10)]
    rtol: f64,
    /// Relative tolerance of the compressible model's integrator (RODAS3), used when any
    /// fidelity.* effect is on
    #[arg(long, value_name = "RTOL", default_value_t = 1e-7)]
    stiff_rtol: f64,
    /// Set any node parameter, as the node's `-p` does (SI units; repeatable; applied
    /// last), e.g. -p fidelity.compressibility.enabled:=true -p leg.foot_mass:=1.0
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE", value_parser = param_override)]
    params: Vec<(String, ParamValue)>,
}

/// `hopper_sim hop`.
#[derive(Args, Debug)]
struct HopArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Hop cycles
    #[arg(long, value_name = "N", default_value_t = 5)]
    hops: u32,
    /// Apex height above the takeoff point for every hop (m; e.g. 30mm)
    #[arg(long, value_name = "HEIGHT", value_parser = length, conflicts_with = "velocity")]
    height: Option<f64>,
    /// Takeoff velocity for every hop (m/s)
    #[arg(long, value_name = "M_PER_S")]
    velocity: Option<f64>,
    /// Pick the precharge for the commanded motion first (as JumpCommand.auto_precharge)
    #[arg(long)]
    auto_precharge: bool,
    /// Print one JSON object instead of text
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// Write the sampled trace (with phase and body height) to this CSV file (SI)
    #[arg(long, value_name = "TRACE.csv")]
    csv: Option<PathBuf>,
    /// Trace sample rate for --csv (Hz; e.g. 1kHz)
    #[arg(long, value_name = "RATE", value_parser = frequency, default_value = "1kHz")]
    rate: f64,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate one jump from rest with the valve fully open and print its result
    Jump {
        #[command(flatten)]
        model: ModelArgs,
        /// Disconnect the accumulator
        #[arg(long)]
        no_accumulator: bool,
        /// Accumulator precharge P0 (Pa; e.g. 92.3bar)
        #[arg(long, value_name = "PRESSURE", value_parser = pressure)]
        precharge: Option<f64>,
        /// Accumulator volume V0 (m^3; e.g. 40mL)
        #[arg(long, value_name = "VOLUME", value_parser = volume)]
        volume: Option<f64>,
        /// Print one JSON object instead of text
        #[arg(long, conflicts_with = "csv")]
        json: bool,
        /// Write the sampled trace to this CSV file (columns in SI units)
        #[arg(long, value_name = "TRACE.csv")]
        csv: Option<PathBuf>,
        /// Trace sample rate for --csv (Hz; e.g. 10kHz)
        #[arg(long, value_name = "RATE", value_parser = frequency, default_value = "10kHz")]
        rate: f64,
        /// Takeoff velocity to reach (m/s): the controller closes the valve at the speed
        /// that gives it, as JumpCommand MODE_TARGET_VELOCITY does on the node
        #[arg(long, value_name = "M_PER_S", allow_negative_numbers = true)]
        velocity: Option<f64>,
        /// Pick the precharge for the commanded motion first (as JumpCommand.auto_precharge)
        #[arg(long, conflicts_with = "no_accumulator")]
        auto_precharge: bool,
    },
    /// Simulate the vertical hopping leg: hop cycles from rest, each push at full effort
    /// or cut off by the controller to reach a takeoff velocity or an apex height
    Hop(HopArgs),
    /// Find the precharge that maximises the load's kinetic energy for a volume
    Optimize {
        #[command(flatten)]
        model: ModelArgs,
        /// Accumulator volume V0 (m^3; e.g. 40mL); default: the settings' volume
        #[arg(long, value_name = "VOLUME", value_parser = volume)]
        volume: Option<f64>,
        /// Lowest precharge searched (Pa)
        #[arg(long, value_name = "PRESSURE", value_parser = pressure, default_value = "1bar")]
        min: f64,
        /// Highest precharge searched (Pa); default just below supply
        #[arg(long, value_name = "PRESSURE", value_parser = pressure)]
        max: Option<f64>,
        /// Print one JSON object instead of text
        #[arg(long)]
        json: bool,
    },
    /// Kinetic energy over a volume x precharge grid (the paper's Fig. 3)
    Sweep {
        #[command(flatten)]
        model: ModelArgs,
        /// Comma-separated accumulator volumes (m^3; e.g. 10mL,20mL,40mL,80mL)
        #[arg(long, value_name = "LIST", default_value = "10mL,20mL,40mL,80mL")]
        volumes: String,
        /// Precharge range start:stop:step (Pa; e.g. 10bar:200bar:1bar)
        #[arg(long, value_name = "RANGE", default_value = "10bar:200bar:1bar")]
        precharge: String,
        /// Write the grid to this CSV file (default: stdout)
        #[arg(long, value_name = "OUT.csv")]
        csv: Option<PathBuf>,
    },
    /// Render the paper's figures 3, 4, 6, 7 and 8 and a 5-hop cycle of the vertical leg
    /// as PNG files from simulations, or figures 4, 6, 7 and 8 of the jumps in a recorded
    /// rosbag2 bag (BAG_DIR) and the hop cycle of each hop sequence in it
    Plot {
        /// A bag directory recorded from the node (metadata.yaml + .mcap); plots its jumps,
        /// overlaid, instead of simulating. The valve limit of Fig. 4 uses the recorded
        /// supply pressure (--supply overrides it) and the settings' valve rating.
        #[arg(value_name = "BAG_DIR")]
        bag: Option<PathBuf>,
        #[command(flatten)]
        model: ModelArgs,
        /// Output directory (created if missing)
        #[arg(long, value_name = "DIR", default_value = "figures")]
        out: PathBuf,
        /// Accumulator volume for figures 4, 6, 7, 8 (m^3)
        #[arg(long, value_name = "VOLUME", value_parser = volume)]
        volume: Option<f64>,
        /// Precharge for figures 4, 6, 7, 8 (Pa); default: the optimum for the volume
        #[arg(long, value_name = "PRESSURE", value_parser = pressure)]
        precharge: Option<f64>,
        /// Volumes for figure 3 (m^3)
        #[arg(long, value_name = "LIST", default_value = "10mL,20mL,40mL,80mL")]
        volumes: String,
    },
}

/// `NAME:=VALUE` with the value typed as a ROS 2 `-p` override.
fn param_override(s: &str) -> Result<(String, ParamValue), String> {
    let (name, value) = s
        .split_once(":=")
        .ok_or_else(|| format!("'{s}' is not NAME:=VALUE"))?;
    if hopper_actuator::config::spec(name).is_none() {
        return Err(format!(
            "'{name}' is not a parameter (the README's parameter table lists them)"
        ));
    }
    Ok((name.to_string(), parse_param_value(value)?))
}

fn quantity(s: &str, d: Dimension) -> Result<f64, String> {
    parse_quantity(s, d).map_err(|e| e.to_string())
}
fn pressure(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Pressure)
}
fn volume(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Volume)
}
fn frequency(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Frequency)
}
fn length(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Length)
}
fn mass(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Mass)
}
fn ratio(s: &str) -> Result<f64, String> {
    quantity(s, Dimension::Ratio)
}

/// Settings from defaults, the parameter file and the flags, validated as a whole.
fn settings(m: &ModelArgs, extra: Vec<(&str, ParamValue)>) -> Result<Settings, String> {
    let base = match &m.params_file {
        Some(p) => load_params_file(p, "/hopper_actuator", &Settings::default())
            .map_err(|e| e.to_string())?,
        None => Settings::default(),
    };
    let mut changes: Vec<(String, ParamValue)> = Vec::new();
    let mut add = |name: &str, v: Option<f64>| {
        if let Some(v) = v {
            changes.push((name.to_string(), ParamValue::Double(v)));
        }
    };
    add("supply_pressure", m.supply);
    add("load.mass", m.mass);
    add("accumulator.polytropic_index", m.polytropic_index);
    changes.extend(extra.into_iter().map(|(n, v)| (n.to_string(), v)));
    changes.extend(m.params.iter().cloned());
    base.with_changes(&changes)
}

fn sim_options(m: &ModelArgs) -> SimOptions {
    SimOptions {
        rtol: m.rtol,
        stiff_rtol: m.stiff_rtol,
        ..SimOptions::default()
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // One line: clap's first line names the flag and the reason.
            let text = e.render().to_string();
            eprintln!(
                "hopper_sim: {}",
                text.lines()
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hopper_sim: {e}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Jump {
            model,
            no_accumulator,
            precharge,
            volume,
            json,
            csv,
            rate,
            velocity,
            auto_precharge,
        } => {
            let mut extra = vec![];
            if let Some(p) = precharge {
                extra.push(("accumulator.precharge_pressure", ParamValue::Double(p)));
            }
            if let Some(v) = volume {
                extra.push(("accumulator.volume", ParamValue::Double(v)));
            }
            if no_accumulator {
                extra.push(("accumulator.enabled", ParamValue::Bool(false)));
            } else if precharge.is_some() || volume.is_some() {
                extra.push(("accumulator.enabled", ParamValue::Bool(true)));
            }
            let s = settings(&model, extra)?;
            if velocity.is_some() || auto_precharge {
                let command = Commanded {
                    velocity,
                    auto_precharge,
                    json,
                    csv,
                    rate,
                };
                return run_commanded_jump(&s, &sim_options(&model), &command);
            }
            let mut opts = sim_options(&model);
            if csv.is_some() {
                opts.sample_rate = Some(rate);
            }
            let report = simulate_with_baseline(&s.actuator, &opts).map_err(|e| e.to_string())?;
            if let Some(path) = &csv {
                write_trace_csv(path, &report.jump.trace)?;
            }
            if json {
                println!("{}", jump_json(&report));
            } else {
                print_jump(&report);
                if let Some(path) = &csv {
                    println!(
                        "  trace              {} samples at {} Hz -> {}",
                        report.jump.trace.len(),
                        rate,
                        path.display()
                    );
                }
            }
            Ok(())
        }
        Command::Hop(a) => run_hops(&a),
        Command::Optimize {
            model,
            volume,
            min,
            max,
            json,
        } => {
            let s = settings(&model, vec![])?;
            let vol = volume.unwrap_or(s.actuator.accumulator.volume);
            let o = optimal_precharge(
                &s.actuator,
                vol,
                &sim_options(&model),
                &OptimizeOptions {
                    min_precharge: min,
                    max_precharge: max.unwrap_or(f64::INFINITY),
                    ..OptimizeOptions::default()
                },
            )
            .map_err(|e| e.to_string())?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&o).map_err(|e| e.to_string())?
                );
            } else {
                println!(
                    "optimal precharge for {:.1} mL: {:.2} bar",
                    vol * 1e6,
                    o.optimal_precharge / 1e5
                );
                println!(
                    "  kinetic energy     {:.2} J ({:.4} m/s)",
                    o.kinetic_energy, o.takeoff_velocity
                );
                println!(
                    "  work amplification {:.4} (without accumulator {:.2} J)",
                    o.work_amplification, o.baseline_kinetic_energy
                );
                println!("  jumps simulated    {}", o.evaluations);
            }
            Ok(())
        }
        Command::Sweep {
            model,
            volumes,
            precharge,
            csv,
        } => {
            let s = settings(&model, vec![])?;
            let vols =
                parse_list(&volumes, Dimension::Volume).map_err(|e| format!("--volumes: {e}"))?;
            let pres = parse_range(&precharge, Dimension::Pressure)
                .map_err(|e| format!("--precharge: {e}"))?;
            if let Some(v) = vols.iter().find(|v| **v <= 0.0) {
                return Err(format!("--volumes: volumes must be > 0, got {v} m^3"));
            }
            if let Some(p) = pres.iter().find(|p| **p <= 0.0) {
                return Err(format!("--precharge: precharges must be > 0, got {p} Pa"));
            }
            let grid = sweep(&s.actuator, &vols, &pres, &sim_options(&model))
                .map_err(|e| e.to_string())?;
            let out: Box<dyn std::io::Write> = match &csv {
                Some(p) => Box::new(
                    std::fs::File::create(p)
                        .map_err(|e| format!("cannot write {}: {e}", p.display()))?,
                ),
                None => Box::new(std::io::stdout()),
            };
            let mut w = csv::Writer::from_writer(out);
            let io = |e: csv::Error| e.to_string();
            w.write_record([
                "volume_m3",
                "precharge_Pa",
                "kinetic_energy_J",
                "takeoff_velocity_m_per_s",
                "work_amplification",
                "end_reason",
                "separation_time_s",
            ])
            .map_err(io)?;
            for p in &grid {
                w.write_record([
                    p.volume.to_string(),
                    p.precharge.to_string(),
                    p.kinetic_energy.to_string(),
                    p.takeoff_velocity.to_string(),
                    p.work_amplification.to_string(),
                    p.end_reason.as_str().to_string(),
                    p.separation_time.to_string(),
                ])
                .map_err(io)?;
            }
            w.flush().map_err(|e| e.to_string())?;
            if let Some(p) = &csv {
                eprintln!(
                    "{} points ({} volumes x {} precharges) -> {}",
                    grid.len(),
                    vols.len(),
                    pres.len(),
                    p.display()
                );
            }
            Ok(())
        }
        Command::Plot {
            bag: Some(bag),
            model,
            out,
            ..
        } => {
            let s = settings(&model, vec![])?;
            for f in plot_bag(&bag, &s, model.supply, &out)? {
                println!("{}", f.display());
            }
            Ok(())
        }
        Command::Plot {
            bag: None,
            model,
            out,
            volume,
            precharge,
            volumes,
        } => {
            let s = settings(&model, vec![])?;
            let vols =
                parse_list(&volumes, Dimension::Volume).map_err(|e| format!("--volumes: {e}"))?;
            let mut files = plot::paper_figures(
                &s.actuator,
                &sim_options(&model),
                volume,
                precharge,
                &vols,
                &out,
            )?;
            files.push(hop_cycle_figure(&s, &sim_options(&model), &out)?);
            for f in files {
                println!("{}", f.display());
            }
            Ok(())
        }
    }
}

/// `hopper_sim jump --velocity` / `--auto-precharge`: what the node does for that
/// JumpCommand.
struct Commanded {
    velocity: Option<f64>,
    auto_precharge: bool,
    json: bool,
    csv: Option<PathBuf>,
    rate: f64,
}

/// One commanded jump through the same [`Actuator`] the node drives, so its numbers are
/// the node's JumpResult for that command.
///
/// [`Actuator`]: hopper_actuator::actuator::Actuator
fn run_commanded_jump(s: &Settings, opts: &SimOptions, c: &Commanded) -> Result<(), String> {
    use hopper_actuator::actuator::{Actuator, JumpRequest, SimulatedActuator};
    let (mode, target) = match c.velocity {
        Some(v) => (1, v), // JumpCommand.MODE_TARGET_VELOCITY
        None => (0, 0.0),  // MODE_MAX_EFFORT
    };
    // Without --csv the trace is still sampled (the node's path needs a rate), sparsely.
    let rate = if c.csv.is_some() { c.rate } else { 100.0 };
    let request = JumpRequest::new(mode, target, 1, c.auto_precharge, rate)?;
    let actuator = SimulatedActuator { options: *opts };
    let run = actuator.jump(s, &request)?;
    let h = run.hops.first().ok_or("the jump produced no result")?;
    if let Some(path) = &c.csv {
        write_hop_csv(path, &run.trace)?;
    }
    if c.json {
        let mut v = serde_json::to_value(h).map_err(|e| e.to_string())?;
        if let Some(o) = v.as_object_mut() {
            o.remove("samples");
            o.insert("mode".into(), serde_json::json!(mode));
            o.insert("target".into(), serde_json::json!(target));
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    match c.velocity {
        Some(v) => println!("jump to a takeoff velocity of {v:.4} m/s"),
        None => println!("jump at full effort"),
    }
    println!(
        "  accumulator        {:.1} mL at {:.2} bar{}",
        h.accumulator_volume * 1e6,
        h.precharge_pressure / 1e5,
        if c.auto_precharge {
            " (auto precharge)"
        } else {
            ""
        }
    );
    println!("  takeoff velocity   {:.4} m/s", h.takeoff_velocity);
    println!(
        "  kinetic energy     {:.2} J (work amplification {:.4})",
        h.kinetic_energy, h.work_amplification
    );
    println!(
        "  ended by           {} at {:.5} s, x = {:.2} mm",
        h.end_reason,
        h.separation_time,
        h.separation_position * 1e3
    );
    println!(
        "  supply energy      {:.2} J (residual {:.2e} J)",
        h.supply_energy, h.energy_residual
    );
    if h.apex_height > 0.0 {
        println!("  apex height        {:.2} mm", h.apex_height * 1e3);
    }
    if let Some(path) = &c.csv {
        println!(
            "  trace              {} samples at {} Hz -> {}",
            run.trace.len(),
            c.rate,
            path.display()
        );
    }
    Ok(())
}

/// `hopper_sim hop`: the leg mounted vertically, `hops` cycles toward the target.
fn run_hops(a: &HopArgs) -> Result<(), String> {
    use hopper_actuator::hop::{check_target, simulate_hops, Orientation, Target};
    let (model, hops, json, rate) = (&a.model, a.hops, a.json, a.rate);
    let (height, velocity, auto_precharge, csv) = (a.height, a.velocity, a.auto_precharge, &a.csv);
    use hopper_actuator::optimize::optimal_precharge_for_motion;
    if !(1..=hopper_actuator::actuator::MAX_HOPS).contains(&hops) {
        return Err(format!(
            "--hops {hops}: 1 to {} hop cycles",
            hopper_actuator::actuator::MAX_HOPS
        ));
    }
    let s = settings(
        model,
        vec![("leg.orientation", ParamValue::String("vertical".into()))],
    )?;
    let target = match (height, velocity) {
        (Some(h), _) => Target::Height(h),
        (_, Some(v)) => Target::Velocity(v),
        _ => Target::MaxEffort,
    };
    let mut opts = sim_options(model);
    let mut params = s.actuator;
    if auto_precharge {
        if !params.accumulator.enabled {
            return Err("--auto-precharge needs accumulator.enabled = true".into());
        }
        let best = optimal_precharge_for_motion(
            &params,
            &s.leg,
            target,
            &opts,
            &OptimizeOptions::default(),
        )
        .map_err(|e| format!("auto precharge: {e}"))?;
        params.accumulator.precharge_pressure = best.precharge;
    }
    check_target(&params, &s.leg, target, &opts)?;
    if csv.is_some() {
        opts.sample_rate = Some(rate);
    }
    let run = simulate_hops(&params, &s.leg, target, hops, &opts).map_err(|e| e.to_string())?;
    debug_assert_eq!(s.leg.orientation, Orientation::Vertical);
    if let Some(path) = csv {
        write_hop_csv(path, &run.trace)?;
    }
    if json {
        let v = serde_json::json!({
            "target": match target {
                Target::MaxEffort => serde_json::json!({"mode": "max_effort"}),
                Target::Velocity(v) => serde_json::json!({"mode": "target_velocity", "value": v}),
                Target::Height(h) => serde_json::json!({"mode": "target_height", "value": h}),
            },
            "precharge_pressure": params.accumulator.precharge_pressure,
            "fidelity": if params.fidelity.any_enabled() { "compressible" } else { "paper" },
            "hops": run.hops,
            "energy": run.energy,
            "potential_energy": run.potential_energy,
            "impact_loss": run.impact_loss,
            "end_time": run.end_time,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!(
        "{} hop(s) of the vertical leg, {}, {}{}",
        run.hops.len(),
        match target {
            Target::MaxEffort => "max effort".to_string(),
            Target::Velocity(v) => format!("takeoff velocity {v:.4} m/s"),
            Target::Height(h) => format!("apex height {:.1} mm", h * 1e3),
        },
        if params.fidelity.any_enabled() {
            "compressible model"
        } else {
            "paper fidelity"
        },
        if auto_precharge {
            format!(
                ", precharge {:.2} bar",
                params.accumulator.precharge_pressure / 1e5
            )
        } else {
            String::new()
        }
    );
    println!(
        "  hop  takeoff m/s  ended by      apex mm  supply J  landing peak N  back into gas J"
    );
    for h in &run.hops {
        println!(
            "  {:>3}  {:>11.4}  {:<12}  {:>7.2}  {:>8.1}  {:>14.0}  {:>15.2}",
            h.index,
            h.takeoff_velocity,
            h.takeoff_reason.as_str(),
            h.apex_height * 1e3,
            h.supply_energy,
            h.peak_landing_force.unwrap_or(0.0),
            h.landing_energy_recovered.unwrap_or(0.0)
        );
    }
    let e = &run.energy;
    println!(
        "  energy: supply {:.1} J, residual {:.2e} J; {:.3} s simulated",
        e.supply, e.residual, run.end_time
    );
    if let Some(path) = csv {
        println!(
            "  trace: {} samples at {} Hz -> {}",
            run.trace.len(),
            rate,
            path.display()
        );
    }
    Ok(())
}

/// Five max-effort hops of the leg mounted vertically, with the settings as they are
/// (fidelity included), as `hop_cycle.png` in `out`.
fn hop_cycle_figure(s: &Settings, opts: &SimOptions, out: &Path) -> Result<PathBuf, String> {
    use hopper_actuator::hop::{simulate_hops, Orientation, Target};
    let leg = hopper_actuator::hop::LegParams {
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
    let fidelity = if s.actuator.fidelity.any_enabled() {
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

/// Figs. 4, 6, 7, 8 of every jump in a recorded bag, and the hop cycle of each
/// vertical-leg jump.
#[cfg(feature = "ros")]
fn plot_bag(
    bag: &Path,
    s: &Settings,
    supply: Option<f64>,
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    use hopper_actuator::model::ServoValve;
    use hopper_actuator::record::{jumps::recorded_jumps, read::read_bag};
    let b = read_bag(bag).map_err(|e| e.to_string())?;
    let jumps = recorded_jumps(&b)?;
    if jumps.is_empty() {
        return Err(format!(
            "{}: no jumps recorded (no Pressures/Flows/PistonState messages)",
            bag.display()
        ));
    }
    let supply = supply
        .or_else(|| jumps.iter().find_map(|j| j.supply_pressure()))
        .unwrap_or(s.actuator.supply_pressure);
    let series: Vec<_> = jumps.iter().map(|j| j.series()).collect();
    for j in &jumps {
        eprintln!(
            "{}: {} samples{}",
            j.label(),
            j.piston.len(),
            if !j.results.is_empty() {
                ""
            } else {
                ", no JumpResult"
            }
        );
    }
    let mut files = plot::jump_figures(out, &series, &ServoValve::from(&s.actuator.valve), supply)?;
    // Vertical-leg jumps also get their hop cycle.
    for j in &jumps {
        if let Some(h) = j.hop_series() {
            let path = out.join(format!("hop_cycle_jump{}.png", j.jump_id));
            plot::hop_figure(&path, &h)?;
            files.push(path);
        }
    }
    Ok(files)
}

#[cfg(not(feature = "ros"))]
fn plot_bag(
    bag: &Path,
    _s: &Settings,
    _supply: Option<f64>,
    _out: &Path,
) -> Result<Vec<PathBuf>, String> {
    Err(format!(
        "cannot plot {}: hopper_sim was built without the `ros` feature (CDR messages)",
        bag.display()
    ))
}

fn jump_json(r: &JumpReport) -> String {
    let s = &r.jump.summary;
    let v = serde_json::json!({
        "takeoff_velocity": s.takeoff_velocity,
        "kinetic_energy": s.kinetic_energy,
        "separation_time": s.separation_time,
        "separation_position": s.separation_position,
        "end_reason": s.end_reason.as_str(),
        "supply_energy": s.energy.supply,
        "energy_residual": s.energy.residual,
        "energy": s.energy,
        "peak_power": s.peak_power,
        "peak_chamber_a_pressure": s.peak_chamber_a_pressure,
        "peak_chamber_b_pressure": s.peak_chamber_b_pressure,
        "peak_gas_pressure": s.peak_gas_pressure,
        "peak_oil_volume": s.peak_oil_volume,
        "accumulator_enabled": s.accumulator_enabled,
        "accumulator_empty_time": s.accumulator_empty_time,
        "precharge_pressure": s.precharge_pressure,
        "accumulator_volume": s.accumulator_volume,
        "work_amplification": r.work_amplification,
        "baseline_kinetic_energy": r.baseline_kinetic_energy,
        "events": s.events,
        "steps": s.steps,
    });
    serde_json::to_string_pretty(&v).expect("plain numbers serialise")
}

fn print_jump(r: &JumpReport) {
    let s = &r.jump.summary;
    if s.accumulator_enabled {
        println!(
            "jump with a {:.1} mL accumulator at {:.2} bar",
            s.accumulator_volume * 1e6,
            s.precharge_pressure / 1e5
        );
    } else {
        println!("jump without accumulator");
    }
    println!("  takeoff velocity   {:.4} m/s", s.takeoff_velocity);
    println!(
        "  kinetic energy     {:.2} J (work amplification {:.4}; without accumulator {:.2} J)",
        s.kinetic_energy, r.work_amplification, r.baseline_kinetic_energy
    );
    println!(
        "  ended by           {} at {:.5} s, x = {:.2} mm",
        s.end_reason.as_str(),
        s.separation_time,
        s.separation_position * 1e3
    );
    if let Some(t) = s.accumulator_empty_time {
        println!(
            "  accumulator empty  at {t:.5} s (held at most {:.3} mL of oil)",
            s.peak_oil_volume * 1e6
        );
    }
    let e = &s.energy;
    println!("  supply energy      {:.2} J = throttling {:.2} + friction {:.2} + tank {:.2} + gas {:.2} + kinetic {:.2} J", e.supply, e.throttling, e.friction, e.tank, e.gas_stored, e.kinetic);
    if e.inlet_throttling != 0.0 || e.leakage != 0.0 || e.oil_compression != 0.0 {
        println!(
            "                     + accumulator inlet {:.2} + leakage {:.2} + oil compression {:.2} J",
            e.inlet_throttling, e.leakage, e.oil_compression
        );
    }
    println!(
        "  energy residual    {:.2e} J ({:.1e} of supply)",
        e.residual,
        e.residual / e.supply
    );
    println!("  peak power         {:.1} W", s.peak_power);
    println!(
        "  peak pressures     A {:.1} bar, B {:.1} bar, gas {:.1} bar",
        s.peak_chamber_a_pressure / 1e5,
        s.peak_chamber_b_pressure / 1e5,
        s.peak_gas_pressure / 1e5
    );
}

/// A hop run's trace: the jump columns plus phase, body height and body velocity.
fn write_hop_csv(path: &Path, trace: &[hopper_actuator::hop::HopSample]) -> Result<(), String> {
    use hopper_actuator::hop::Phase;
    write_csv(
        path,
        trace,
        |h| &h.sample,
        &["phase", "height_m", "body_velocity_m_per_s"],
        |h| {
            let phase = match h.phase {
                Phase::Stance => "stance",
                Phase::Flight => "flight",
                Phase::Landing => "landing",
            };
            vec![
                phase.to_string(),
                h.height.to_string(),
                h.body_velocity.to_string(),
            ]
        },
    )
}

fn write_trace_csv(path: &Path, trace: &[Sample]) -> Result<(), String> {
    write_csv(path, trace, |s| s, &[], |_| Vec::new())
}

/// One row per element: the sample's columns, then `extra`'s.
fn write_csv<T>(
    path: &Path,
    rows: &[T],
    sample: impl Fn(&T) -> &Sample,
    extra_header: &[&str],
    extra: impl Fn(&T) -> Vec<String>,
) -> Result<(), String> {
    let err = |e: csv::Error| format!("cannot write {}: {e}", path.display());
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    w.write_record(
        [
            "time_s",
            "p_supply_Pa",
            "p_tank_Pa",
            "p_a_Pa",
            "p_b_Pa",
            "p_gas_Pa",
            "q_valve_m3_per_s",
            "q_accumulator_m3_per_s",
            "q_a_m3_per_s",
            "q_b_m3_per_s",
            "gas_volume_m3",
            "position_m",
            "velocity_m_per_s",
            "acceleration_m_per_s2",
            "force_N",
            "power_W",
            "valve_opening",
            "in_contact",
            "accumulator_holding",
        ]
        .iter()
        .chain(extra_header)
        .copied()
        .collect::<Vec<_>>(),
    )
    .map_err(err)?;
    for row in rows {
        let s = sample(row);
        let f = |x: f64| x.to_string();
        let mut record = vec![
            f(s.time),
            f(s.p_supply),
            f(s.p_tank),
            f(s.p_a),
            f(s.p_b),
            f(s.p_gas),
            f(s.q_valve),
            f(s.q_accumulator),
            f(s.q_a),
            f(s.q_b),
            f(s.gas_volume),
            f(s.position),
            f(s.velocity),
            f(s.acceleration),
            f(s.force),
            f(s.power),
            f(s.valve_opening),
            s.in_contact.to_string(),
            s.accumulator_holding.to_string(),
        ];
        record.extend(extra(row));
        w.write_record(&record).map_err(err)?;
    }
    w.flush()
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
