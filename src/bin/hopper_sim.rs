//! `hopper_sim`: the physics core on the command line. Jumps, the optimal precharge, the
//! Fig. 3 sweep and the paper's figures, with SI units inside and units on every flag.
//!
//! Arguments and dispatch only: the runs, CSV, JSON, text and figures are
//! `hopper_actuator::output`'s; this prints what they return.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use hopper_actuator::output::figures::BagJumps;
use hopper_actuator::output::report::TraceFile;
use hopper_actuator::output::{self, runs};
use hopper_actuator::params::table::{load_params_file, parse_param_value, ParamValue, Settings};
use hopper_actuator::scenario::actuator::MAX_HOPS;
use hopper_actuator::scenario::jump::simulate_with_baseline;
use hopper_actuator::scenario::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;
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
    /// Relative tolerance of the paper model's integrator (DOP853)
    #[arg(long, value_name = "RTOL", default_value_t = 1e-10)]
    rtol: f64,
    /// Relative tolerance of the compressible model's integrator (RODAS3), used when any
    /// fidelity.* effect is on
    #[arg(long, value_name = "RTOL", default_value_t = 1e-7)]
    stiff_rtol: f64,
    /// Valve opening u held through each push (0 < u <= 1; 1 = fully open, the paper's
    /// jump): a partly open valve meters the flow, q = u*q_n*sqrt(dp/p_n)
    #[arg(long, value_name = "U", default_value_t = 1.0)]
    opening: f64,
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
    /// Simulate one jump from rest with the valve open (fully, or at --opening) and print its
    /// result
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
    /// Work on a rosbag2 bag the node recorded
    #[command(subcommand)]
    Bag(BagCommand),
}

#[derive(Subcommand, Debug)]
enum BagCommand {
    /// Finish a bag whose node was killed (SIGKILL, OOM killer, power loss): rewrites each
    /// unfinished MCAP file from its complete records (every answered jump) with the
    /// summary, chunk indexes and statistics that seeking readers (rosbags, mcap) need, and
    /// rewrites metadata.yaml to match. Finished files are kept as they are
    #[command(visible_alias = "reindex")]
    Recover {
        /// The bag directory (record.path)
        #[arg(value_name = "BAG_DIR")]
        dir: PathBuf,
    },
}

/// `NAME:=VALUE` with the value typed as a ROS 2 `-p` override.
fn param_override(s: &str) -> Result<(String, ParamValue), String> {
    let (name, value) = s
        .split_once(":=")
        .ok_or_else(|| format!("'{s}' is not NAME:=VALUE"))?;
    if hopper_actuator::params::table::spec(name).is_none() {
        return Err(format!(
            "'{name}' is not a parameter (the parameter table in docs/node.md lists them)"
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
        valve_opening: m.opening,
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
            let extra = accumulator_overrides(no_accumulator, precharge, volume);
            let s = settings(&model, extra)?;
            let trace = csv.as_deref().map(|path| TraceFile { path, rate });
            if velocity.is_some() || auto_precharge {
                // What the node does for that JumpCommand.
                let command = runs::Command {
                    velocity,
                    auto_precharge,
                    rate: trace.map(|t| t.rate),
                };
                return commanded_jump(&s, &model, command, json, trace);
            }
            jump(&s, &model, json, trace)
        }
        Command::Hop(a) => hop(&a),
        Command::Optimize {
            model,
            volume,
            min,
            max,
            json,
        } => optimize(&model, volume, min, max, json),
        Command::Sweep {
            model,
            volumes,
            precharge,
            csv,
        } => sweep_grid(&model, &volumes, &precharge, csv.as_deref()),
        Command::Plot {
            bag: Some(bag),
            model,
            out,
            ..
        } => plot_bag(&bag, &model, &out),
        Command::Bag(BagCommand::Recover { dir }) => recover_bag(&dir),
        Command::Plot {
            bag: None,
            model,
            out,
            volume,
            precharge,
            volumes,
        } => plot_simulated(&model, &out, volume, precharge, &volumes),
    }
}

/// `hopper_sim jump`'s accumulator flags as parameter overrides: `--precharge` and
/// `--volume` set it (and connect it), `--no-accumulator` disconnects it.
fn accumulator_overrides(
    no_accumulator: bool,
    precharge: Option<f64>,
    volume: Option<f64>,
) -> Vec<(&'static str, ParamValue)> {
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
    extra
}

/// `hopper_sim jump --velocity` / `--auto-precharge`: the jump the node runs for that
/// JumpCommand.
fn commanded_jump(
    s: &Settings,
    model: &ModelArgs,
    command: runs::Command,
    json: bool,
    trace: Option<TraceFile>,
) -> Result<(), String> {
    let c = runs::commanded_jump(s, &sim_options(model), command)?;
    if let Some(t) = trace {
        output::csv::write_file(t.path, &c.trace)?;
    }
    if json {
        println!("{}", output::json::commanded(&command, &c));
    } else {
        print!("{}", output::report::commanded(&command, &c, trace));
    }
    Ok(())
}

/// `hopper_sim jump`: the paper's jump at full effort, beside its no-accumulator baseline.
fn jump(
    s: &Settings,
    model: &ModelArgs,
    json: bool,
    trace: Option<TraceFile>,
) -> Result<(), String> {
    let mut opts = sim_options(model);
    if let Some(t) = trace {
        opts.sample_rate = Some(t.rate);
    }
    let report = simulate_with_baseline(&s.actuator, &opts).map_err(|e| e.to_string())?;
    if let Some(t) = trace {
        output::csv::write_file(t.path, &report.samples())?;
    }
    if json {
        println!("{}", output::json::jump(&report));
    } else {
        print!("{}", output::report::jump(&report, trace));
    }
    Ok(())
}

/// `hopper_sim optimize`: the precharge that maximises the kinetic energy for a volume.
fn optimize(
    model: &ModelArgs,
    volume: Option<f64>,
    min: f64,
    max: Option<f64>,
    json: bool,
) -> Result<(), String> {
    let s = settings(model, vec![])?;
    let vol = volume.unwrap_or(s.actuator.accumulator.volume);
    let o = optimal_precharge(
        &s.actuator,
        vol,
        &sim_options(model),
        &OptimizeOptions {
            min_precharge: min,
            max_precharge: max.unwrap_or(f64::INFINITY),
            ..OptimizeOptions::default()
        },
    )
    .map_err(|e| e.to_string())?;
    if json {
        println!("{}", output::json::optimum(&o));
    } else {
        print!("{}", output::report::optimum(&o));
    }
    Ok(())
}

/// `hopper_sim sweep`: the kinetic energy over a volume x precharge grid, as CSV.
fn sweep_grid(
    model: &ModelArgs,
    volumes: &str,
    precharge: &str,
    csv: Option<&Path>,
) -> Result<(), String> {
    let s = settings(model, vec![])?;
    let vols = parse_list(volumes, Dimension::Volume).map_err(|e| format!("--volumes: {e}"))?;
    let pres =
        parse_range(precharge, Dimension::Pressure).map_err(|e| format!("--precharge: {e}"))?;
    if let Some(v) = vols.iter().find(|v| **v <= 0.0) {
        return Err(format!("--volumes: volumes must be > 0, got {v} m^3"));
    }
    if let Some(p) = pres.iter().find(|p| **p <= 0.0) {
        return Err(format!("--precharge: precharges must be > 0, got {p} Pa"));
    }
    let grid = sweep(&s.actuator, &vols, &pres, &sim_options(model)).map_err(|e| e.to_string())?;
    match csv {
        Some(p) => {
            let file = std::fs::File::create(p)
                .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
            output::csv::write(file, &grid).map_err(|e| e.to_string())?;
            eprint!(
                "{}",
                output::report::sweep(grid.len(), vols.len(), pres.len(), p)
            );
        }
        None => output::csv::write(std::io::stdout(), &grid).map_err(|e| e.to_string())?,
    }
    Ok(())
}

/// `hopper_sim plot BAG_DIR`: the figures of a recorded bag's jumps.
fn plot_bag(bag: &Path, model: &ModelArgs, out: &Path) -> Result<(), String> {
    let s = settings(model, vec![])?;
    let jumps = BagJumps::read(bag)?;
    eprint!("{}", jumps.summary());
    for f in jumps.figures(&s, model.supply, out)? {
        println!("{}", f.display());
    }
    Ok(())
}

/// `hopper_sim bag recover`: finishes a killed node's bag.
fn recover_bag(dir: &Path) -> Result<(), String> {
    let r = hopper_actuator::record::recover::recover(dir).map_err(|e| e.to_string())?;
    for f in &r.files {
        if f.was_finished {
            println!("{}: finished, kept: {} messages", f.name, f.messages);
        } else {
            println!(
                "{}: recovered {} messages ({} -> {} bytes)",
                f.name, f.messages, f.bytes_before, f.bytes_after
            );
        }
    }
    println!(
        "{}: {} messages in {} file(s), metadata.yaml rewritten{}",
        dir.display(),
        r.info.message_count,
        r.files.len(),
        if r.repaired() {
            ""
        } else {
            " (nothing needed recovering)"
        }
    );
    Ok(())
}

/// `hopper_sim plot`: the paper's figures from simulations.
fn plot_simulated(
    model: &ModelArgs,
    out: &Path,
    volume: Option<f64>,
    precharge: Option<f64>,
    volumes: &str,
) -> Result<(), String> {
    let s = settings(model, vec![])?;
    let vols = parse_list(volumes, Dimension::Volume).map_err(|e| format!("--volumes: {e}"))?;
    let opts = sim_options(model);
    for f in output::figures::simulated(&s, &opts, volume, precharge, &vols, out)? {
        println!("{}", f.display());
    }
    Ok(())
}

/// `hopper_sim hop`: the leg mounted vertically, `hops` cycles toward the target.
fn hop(a: &HopArgs) -> Result<(), String> {
    if !(1..=MAX_HOPS).contains(&a.hops) {
        return Err(format!("--hops {}: 1 to {MAX_HOPS} hop cycles", a.hops));
    }
    let s = settings(
        &a.model,
        vec![("leg.orientation", ParamValue::String("vertical".into()))],
    )?;
    let target = match (a.height, a.velocity) {
        (Some(h), _) => Target::Height(h),
        (_, Some(v)) => Target::Velocity(v),
        _ => Target::MaxEffort,
    };
    if a.auto_precharge && !s.actuator.accumulator.enabled {
        return Err("--auto-precharge needs accumulator.enabled = true".into());
    }
    let mut opts = sim_options(&a.model);
    if a.csv.is_some() {
        opts.sample_rate = Some(a.rate);
    }
    let (params, run) = runs::hops(&s, target, a.hops, a.auto_precharge, &opts)?;
    if let Some(path) = &a.csv {
        output::csv::write_file(path, &run.trace)?;
    }
    if a.json {
        println!("{}", output::json::hops(target, &params, &run));
    } else {
        let trace = a
            .csv
            .as_deref()
            .map(|path| TraceFile { path, rate: a.rate });
        print!(
            "{}",
            output::report::hops(target, (&params, a.auto_precharge), &run, trace)
        );
    }
    Ok(())
}
