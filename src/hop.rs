//! The jump controller and the vertical hopping leg (paper fidelity: incompressible oil,
//! massless piston and leg). With any `fidelity.*` effect on, [`simulate_hops`] runs
//! [`crate::hop_compressible`] instead (foot mass, compressible chambers).
//!
//! Controller: the valve is fully open from t = 0, so the accumulator stores and returns
//! energy exactly as in the paper, and it closes when the load reaches the takeoff
//! velocity the command asks for (`sqrt(2*g*h)` for an apex height h). A closed 4-way
//! valve blocks chamber B, so the piston stops and the load leaves at that velocity:
//! the amplification is used, not throttled away, and the oil left in the accumulator
//! is kept for the landing.
//!
//! Vertical leg, one hop cycle:
//! - stance: foot on the ground, body height z = leg extension x, m*a = F - B*v - m*g;
//!   takeoff when the push F - B*v falls to zero, at the stroke end, or at valve cutoff;
//! - flight: the body is ballistic; the massless piston moves at the speed where its
//!   hydraulic force balances friction (F(v_p) = B*v_p, solved by bisection), with the
//!   valve reversed until the leg is retracted to `landing_extension`, then the valve
//!   closes (a leg that took off shorter stays as it is, so the foot stays clear);
//! - landing: kinematic ground contact at touchdown (foot height z - x reaches 0): the
//!   massless leg takes the body's velocity with no impulse. The valve stays closed, so
//!   chamber A's oil can only go into the accumulator: the stiffening air spring stops
//!   the body (the paper's third advantage). Without accumulator the leg lands through
//!   the valve to tank instead (an orifice damper). At the bottom (v = 0) the next push
//!   starts.
//!
//! Ground contact is kinematic (rigid ground, massless foot) rather than a spring-damper:
//! with a massless leg a ground spring would only add a stiff mode that says nothing
//! about the actuator, and touchdown stays an exactly located event.

use serde::Serialize;

use crate::integrator::{earliest_crossing, Dopri5, SampleGrid, Tolerances};
use crate::jump::{EnergyAudit, Sample, SimError, SimOptions, EVENT_TIME_TOL};
use crate::model::{AccumulatorMode, Actuator, Outputs};
use crate::params::ActuatorParams;
use nalgebra::SVector;

/// How the cylinder is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// The paper's set-up: the load is pushed horizontally, no gravity, no flight.
    Horizontal,
    /// A hopping leg: gravity on the body, a ground contact, flight and landing.
    Vertical,
}

/// Settings of the leg and its controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct LegParams {
    pub orientation: Orientation,
    /// g (m/s^2), used when vertical.
    pub gravity: f64,
    /// Leg extension the controller sets during flight, ready to land (m).
    pub landing_extension: f64,
    /// |u| used to move the leg during flight (-).
    pub reposition_opening: f64,
    /// m_f: moving mass below the cylinder, piston + rod + foot (kg). Compressible model
    /// only: the paper-fidelity leg is massless.
    pub foot_mass: f64,
    /// K_x: gain of the flight position loop, u_cmd = K_x*(x_ref - x) limited to
    /// `reposition_opening` (1/m). Compressible model only: the paper-fidelity leg moves
    /// at full `reposition_opening` and stops dead.
    pub position_gain: f64,
}

impl Default for LegParams {
    fn default() -> Self {
        LegParams {
            orientation: Orientation::Horizontal,
            gravity: 9.80665,
            landing_extension: 0.08,
            reposition_opening: 1.0,
            foot_mass: 0.5,
            position_gain: 200.0,
        }
    }
}

/// What the command asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// The paper's jump: valve open until the load leaves.
    MaxEffort,
    /// Takeoff velocity (m/s).
    Velocity(f64),
    /// Apex height above the takeoff point (m), vertical leg only.
    Height(f64),
}

/// Phase of the hop cycle (the PistonState `phase` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Stance,
    Flight,
    Landing,
}

/// A trace sample with the leg's phase and the body's height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopSample {
    pub sample: Sample,
    pub phase: Phase,
    /// Body height above its start (m).
    pub height: f64,
    /// Body vertical velocity (m/s); equals the piston velocity in stance and landing.
    pub body_velocity: f64,
}

/// Why a push ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TakeoffReason {
    Separation,
    StrokeEnd,
    ValveCutoff,
}

impl TakeoffReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            TakeoffReason::Separation => "separation",
            TakeoffReason::StrokeEnd => "stroke_end",
            TakeoffReason::ValveCutoff => "valve_cutoff",
        }
    }
}

/// One hop (or, horizontal, the one push).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HopResult {
    /// 1-based.
    pub index: u32,
    /// s since the run started
    pub push_start_time: f64,
    pub takeoff_time: f64,
    pub takeoff_velocity: f64,
    pub takeoff_reason: TakeoffReason,
    /// Leg extension at takeoff (m)
    pub takeoff_extension: f64,
    /// Body height at takeoff (m)
    pub takeoff_height: f64,
    /// J, 0.5*m*v^2 at takeoff
    pub kinetic_energy: f64,
    /// Apex above the takeoff point (m); 0 horizontal.
    pub apex_height: f64,
    pub apex_time: f64,
    /// Supply work from this push's start to the next push's start (or the end) (J).
    pub supply_energy: f64,
    /// Gas energy at takeoff (J): what the accumulator still holds.
    pub gas_energy_at_takeoff: f64,
    pub touchdown_time: Option<f64>,
    pub touchdown_velocity: Option<f64>,
    /// Largest leg force during the landing (N).
    pub peak_landing_force: Option<f64>,
    /// Gas energy gained from touchdown to the bottom of the landing (J).
    pub landing_energy_recovered: Option<f64>,
    /// Leg extension at the bottom of the landing (m).
    pub landing_bottom_extension: Option<f64>,
}

/// A run of one or more hops.
#[derive(Debug, Clone, PartialEq)]
pub struct HopRun {
    pub hops: Vec<HopResult>,
    pub trace: Vec<HopSample>,
    /// Energy audit over the whole run; `kinetic` includes the body's potential energy
    /// m*g*z relative to the start.
    pub energy: EnergyAudit,
    pub potential_energy: f64,
    /// Energy lost in plastic impacts (J): touchdowns of the foot and end stops
    /// (compressible model; 0 at paper fidelity, whose leg is massless).
    pub impact_loss: f64,
    pub end_time: f64,
}

impl HopResult {
    /// A hop that starts its push at `t`, with nothing measured yet.
    pub(crate) fn starting(index: u32, t: f64) -> Self {
        HopResult {
            index,
            push_start_time: t,
            takeoff_time: t,
            takeoff_velocity: 0.0,
            takeoff_reason: TakeoffReason::Separation,
            takeoff_extension: 0.0,
            takeoff_height: 0.0,
            kinetic_energy: 0.0,
            apex_height: 0.0,
            apex_time: t,
            supply_energy: 0.0,
            gas_energy_at_takeoff: 0.0,
            touchdown_time: None,
            touchdown_velocity: None,
            peak_landing_force: None,
            landing_energy_recovered: None,
            landing_bottom_extension: None,
        }
    }
}

// State: leg x, leg/body velocity in contact, gas volume, body z, body velocity, energies.
const N: usize = 9;
type St = SVector<f64, N>;
const X: usize = 0;
const V: usize = 1;
const GAS: usize = 2;
const Z: usize = 3;
const VB: usize = 4;
const ES: usize = 5;
const ET: usize = 6;
const ETH: usize = 7;
const EF: usize = 8;

/// The paper model's state vector from the hop state (x, v, V_gas, energies).
fn core_state(y: &St, v: f64) -> crate::model::State {
    let mut s = crate::model::State::zeros();
    s[0] = y[X];
    s[1] = v;
    s[2] = y[GAS];
    s
}

struct Leg<'a> {
    sys: Actuator,
    leg: &'a LegParams,
    g: f64,
}

impl Leg<'_> {
    fn outputs(&self, y: &St, v: f64, mode: AccumulatorMode, u: f64) -> Outputs {
        self.sys.outputs(&core_state(y, v), mode, u)
    }

    /// Piston velocity of the unloaded, massless piston: net push F(v) - B*v = 0, which
    /// falls monotonically with v.
    fn free_piston_velocity(&self, y: &St, mode: AccumulatorMode, u: f64) -> f64 {
        if u == 0.0 {
            return 0.0;
        }
        let vmax = 4.0 * self.sys.valve.rated_flow / self.sys.cylinder.area_b()
            * (self.sys.supply_pressure / self.sys.valve.rated_pressure_drop)
                .sqrt()
                .max(1.0);
        let f = |v: f64| self.outputs(y, v, mode, u).net_push;
        let (mut lo, mut hi) = (-vmax, vmax);
        if f(lo) <= 0.0 {
            return lo;
        }
        if f(hi) >= 0.0 {
            return hi;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-12 {
                break;
            }
        }
        0.5 * (lo + hi)
    }

    /// Leg velocity in a phase.
    fn leg_velocity(&self, y: &St, phase: Phase, mode: AccumulatorMode, u: f64) -> f64 {
        match phase {
            Phase::Flight => self.free_piston_velocity(y, mode, u),
            _ => y[V],
        }
    }

    fn derivative(&self, y: &St, phase: Phase, mode: AccumulatorMode, u: f64) -> St {
        let v = self.leg_velocity(y, phase, mode, u);
        let o = self.outputs(y, v, mode, u);
        let mut d = St::zeros();
        d[X] = v;
        match phase {
            Phase::Flight => {
                d[Z] = y[VB];
                d[VB] = -self.g;
            }
            _ => {
                let a = o.net_push / self.sys.load.mass - self.g;
                d[V] = a;
                d[Z] = y[V];
                d[VB] = a;
            }
        }
        if mode == AccumulatorMode::Holding {
            d[GAS] = o.q_c;
        }
        d[ES] = o.supply_power;
        d[ET] = o.tank_power;
        d[ETH] = o.throttle_power;
        d[EF] = o.friction_power;
        d
    }

    fn mode_for(&self, y: &St, v: f64, u: f64) -> AccumulatorMode {
        self.sys.mode_for(&core_state(y, v), u)
    }

    /// The accumulator's switching function (see jump.rs): > 0 inside the current mode.
    fn acc_event(&self, y: &St, v: f64, mode: AccumulatorMode, u: f64) -> f64 {
        match (mode, self.sys.accumulator) {
            (AccumulatorMode::Holding, Some(a)) => a.volume - y[GAS],
            (AccumulatorMode::Empty, Some(a)) => {
                a.precharge - self.sys.valve_only_chamber_a_pressure(v, u)
            }
            _ => 1.0,
        }
    }

    fn sample(&self, t: f64, y: &St, phase: Phase, mode: AccumulatorMode, u: f64) -> HopSample {
        let v = self.leg_velocity(y, phase, mode, u);
        let o = self.outputs(y, v, mode, u);
        let acc = match phase {
            Phase::Flight => 0.0,
            _ => o.net_push / self.sys.load.mass - self.g,
        };
        HopSample {
            sample: Sample {
                time: t,
                p_supply: self.sys.supply_pressure,
                p_tank: self.sys.tank_pressure,
                p_a: o.p_a,
                p_b: o.p_b,
                p_gas: o.p_gas,
                q_valve: o.q_v,
                q_accumulator: o.q_c,
                q_a: o.q_a,
                q_b: o.q_b,
                gas_volume: y[GAS],
                position: y[X],
                velocity: v,
                acceleration: acc,
                force: o.force,
                power: o.force * v,
                valve_opening: u,
                in_contact: phase != Phase::Flight,
                accumulator_holding: mode == AccumulatorMode::Holding,
            },
            phase,
            height: y[Z],
            body_velocity: if phase == Phase::Flight { y[VB] } else { y[V] },
        }
    }
}

/// The takeoff velocity the controller closes the valve at, or `None` for max effort.
fn cutoff_velocity(target: Target, leg: &LegParams) -> Result<Option<f64>, String> {
    let check = |x: f64, what: &str| {
        if !(x.is_finite() && x > 0.0) {
            Err(format!(
                "target {what} must be a finite number > 0, got {x}"
            ))
        } else {
            Ok(())
        }
    };
    match target {
        Target::MaxEffort => Ok(None),
        Target::Velocity(v) => {
            check(v, "velocity (m/s)")?;
            Ok(Some(v))
        }
        Target::Height(h) => {
            check(h, "height (m)")?;
            if leg.orientation != Orientation::Vertical {
                return Err("MODE_TARGET_HEIGHT needs leg.orientation = vertical".into());
            }
            Ok(Some((2.0 * leg.gravity * h).sqrt()))
        }
    }
}

/// Largest takeoff velocity (m/s) the actuator reaches from rest with the valve fully
/// open, and the apex height it gives (m; 0 horizontal).
pub fn reachable_maximum(
    params: &ActuatorParams,
    leg: &LegParams,
    opts: &SimOptions,
) -> Result<(f64, f64), SimError> {
    let run = simulate_hops(
        params,
        leg,
        Target::MaxEffort,
        1,
        &SimOptions {
            sample_rate: None,
            ..*opts
        },
    )?;
    let v = run.hops[0].takeoff_velocity;
    Ok((v, run.hops[0].apex_height))
}

/// Checks a target against what the actuator can reach, before any jump; the error
/// says the reachable maximum (and, with fidelity effects, the smallest hop).
pub fn check_target(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    opts: &SimOptions,
) -> Result<(), String> {
    let Some(v_cut) = cutoff_velocity(target, leg)? else {
        return Ok(());
    };
    let (v_max, h_max) = reachable_maximum(params, leg, opts).map_err(|e| e.to_string())?;
    // Heights against the reachable apex (with a foot mass the apex is not v^2/(2g)).
    let too_high = match target {
        Target::Height(h) => h > h_max,
        _ => v_cut > v_max,
    };
    if params.fidelity.any_enabled() && !too_high {
        // Spool lag and oil compliance: even a cutoff at once gives a small hop.
        let (v_min, h_min) =
            crate::hop_compressible::smallest_hop(params, leg, opts).map_err(|e| e.to_string())?;
        match target {
            Target::Height(h) if h < h_min - 1e-3 => {
                return Err(format!(
                    "target apex height {h:.4} m is below the smallest hop {h_min:.4} m the valve can make with these settings (spool lag and oil compliance)"
                ))
            }
            Target::Velocity(v) if v < v_min * (1.0 - 0.01) => {
                return Err(format!(
                    "target takeoff velocity {v:.4} m/s is below the smallest push {v_min:.4} m/s the valve can make with these settings (spool lag and oil compliance)"
                ))
            }
            _ => {}
        }
    }
    if too_high {
        return Err(match target {
            Target::Height(h) => format!(
                "target apex height {h:.4} m is above the reachable maximum {h_max:.4} m with these settings"
            ),
            _ => format!(
                "target takeoff velocity {v_cut:.4} m/s is above the reachable maximum {v_max:.4} m/s with these settings"
            ),
        });
    }
    Ok(())
}

/// Simulates `hops` hop cycles (1 for a single jump; horizontal allows only 1) with the
/// controller aiming at `target`. `max_time` bounds each hop.
pub fn simulate_hops(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    hops: u32,
    opts: &SimOptions,
) -> Result<HopRun, SimError> {
    params
        .check_physical()
        .map_err(SimError::InvalidParameters)?;
    let vertical = leg.orientation == Orientation::Vertical;
    let hops = hops.max(1);
    if !vertical && hops > 1 {
        return Err(SimError::InvalidOptions(
            "continuous hopping needs leg.orientation = vertical".into(),
        ));
    }
    if vertical && !(leg.landing_extension > 0.0 && leg.landing_extension <= params.cylinder.stroke)
    {
        return Err(SimError::InvalidParameters(format!(
            "leg.landing_extension must be in (0, stroke], got {} m",
            leg.landing_extension
        )));
    }
    let v_cut = cutoff_velocity(target, leg).map_err(SimError::InvalidOptions)?;
    if params.fidelity.any_enabled() {
        params
            .fidelity
            .check()
            .map_err(SimError::InvalidParameters)?;
        return crate::hop_compressible::simulate_hops(params, leg, target, hops, opts);
    }
    let sys = Actuator::from(params);
    let lg = Leg {
        sys,
        leg,
        g: if vertical { leg.gravity } else { 0.0 },
    };
    let stroke = sys.cylinder.stroke;
    let atol_e = sys.supply_pressure * sys.cylinder.area_a * stroke;
    let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
    let vs = sys.valve.rated_flow / sys.cylinder.area_a;
    let atol =
        St::from_column_slice(&[stroke, vs, vol, stroke, vs, atol_e, atol_e, atol_e, atol_e])
            * opts.rtol;
    let mut stepper = Dopri5::<N>::new(
        Tolerances {
            rtol: opts.rtol,
            atol,
        },
        opts.max_step,
    );

    let mut y = St::zeros();
    y[GAS] = vol;
    let mut t = 0.0;
    let mut phase = Phase::Stance;
    let mut u = opts.valve_opening;
    let mut mode = lg.mode_for(&y, 0.0, u);
    let o0 = lg.outputs(&y, 0.0, mode, u);
    if o0.net_push <= sys.load.mass * lg.g {
        return Err(SimError::NoMotion(o0.net_push - sys.load.mass * lg.g));
    }
    let mut grid = SampleGrid::new(opts.sample_rate);
    let mut trace = Vec::new();
    if grid.is_some() {
        trace.push(lg.sample(0.0, &y, phase, mode, u));
    }
    let mut results: Vec<HopResult> = Vec::new();
    let mut cur = HopResult::starting(1, 0.0);
    let mut supply_at_push = 0.0;
    let mut gas_at_touchdown = 0.0;
    let mut leg_locked = false;
    let mut apex_seen = false;
    let mut events_seen = 0usize;
    let t_limit = opts.max_time * hops as f64;

    loop {
        let (ph, m, uu) = (phase, mode, u);
        let mut rhs = |_t: f64, y: &St| lg.derivative(y, ph, m, uu);
        let step = stepper
            .step(&mut rhs, t, &y, t_limit)
            .map_err(|f| SimError::StepFailure { t: f.t, h: f.h })?;
        // Event functions per phase; each ends/switches when it falls to <= 0.
        let evf = |y: &St| -> [f64; 4] {
            let v = lg.leg_velocity(y, ph, m, uu);
            let acc = lg.acc_event(y, v, m, uu);
            match ph {
                Phase::Stance => [
                    stroke - y[X],
                    lg.outputs(y, v, m, uu).net_push,
                    acc,
                    v_cut.map_or(1.0, |vc| vc - y[V]),
                ],
                Phase::Flight => [
                    // Leg retracted to its landing extension.
                    if leg_locked {
                        1.0
                    } else {
                        y[X] - leg.landing_extension
                    },
                    // Touchdown: foot height z - x comes back to 0.
                    y[Z] - y[X],
                    acc,
                    // Apex: body velocity falls to 0 (once per flight).
                    if apex_seen { 1.0 } else { y[VB] },
                ],
                Phase::Landing => [
                    // Bottom of the landing: the body stops falling.
                    -y[V], // Bottoming out on the cylinder's end.
                    y[X], acc, 1.0,
                ],
            }
        };
        let g0 = evf(&step.y0);
        let g1 = evf(&step.y1);
        let hit = earliest_crossing(
            step.t0,
            step.t1(),
            &g0,
            &g1,
            |tt, i| evf(&step.eval(tt))[i],
            EVENT_TIME_TOL,
        );
        let t_end = hit.map_or(step.t1(), |(te, _)| te);
        if let Some(g) = grid.as_mut() {
            g.until(t_end, |ts| {
                trace.push(lg.sample(ts, &step.eval(ts), ph, m, uu))
            });
        }
        // Peak landing force on the way.
        if ph == Phase::Landing {
            let f = lg.outputs(&step.truncated_state(t_end), y[V], m, uu).force;
            let f0 = lg.outputs(&step.y0, step.y0[V], m, uu).force;
            let pk = cur.peak_landing_force.get_or_insert(0.0);
            *pk = pk.max(f).max(f0);
        }
        t = t_end;
        y = step.truncated_state(t_end);
        let Some((_, which)) = hit else {
            if t >= t_limit {
                return Err(SimError::Timeout(t_limit));
            }
            continue;
        };
        events_seen += 1;
        if events_seen > 10_000 {
            return Err(SimError::StepFailure { t, h: 0.0 });
        }
        stepper.reset();
        if which == 2 {
            // Accumulator empty or charging: switch the right-hand side.
            let v = lg.leg_velocity(&y, ph, m, uu);
            if m == AccumulatorMode::Holding {
                if let Some(a) = sys.accumulator {
                    y[GAS] = a.volume;
                }
                mode = AccumulatorMode::Empty;
                if ph == Phase::Stance && lg.outputs(&y, v, mode, u).net_push <= 0.0 {
                    takeoff(
                        &lg,
                        &mut y,
                        &mut cur,
                        t,
                        TakeoffReason::Separation,
                        &mut phase,
                        &mut u,
                        &mut mode,
                        vertical,
                        &mut leg_locked,
                    );
                }
            } else {
                mode = AccumulatorMode::Holding;
            }
            if !vertical && phase == Phase::Flight {
                break;
            }
            continue;
        }
        match (ph, which) {
            (Phase::Stance, 0) => {
                y[X] = stroke;
                takeoff(
                    &lg,
                    &mut y,
                    &mut cur,
                    t,
                    TakeoffReason::StrokeEnd,
                    &mut phase,
                    &mut u,
                    &mut mode,
                    vertical,
                    &mut leg_locked,
                );
            }
            (Phase::Stance, 1) => {
                takeoff(
                    &lg,
                    &mut y,
                    &mut cur,
                    t,
                    TakeoffReason::Separation,
                    &mut phase,
                    &mut u,
                    &mut mode,
                    vertical,
                    &mut leg_locked,
                );
            }
            (Phase::Stance, 3) => {
                takeoff(
                    &lg,
                    &mut y,
                    &mut cur,
                    t,
                    TakeoffReason::ValveCutoff,
                    &mut phase,
                    &mut u,
                    &mut mode,
                    vertical,
                    &mut leg_locked,
                );
            }
            (Phase::Flight, 0) => {
                // Leg at its landing extension: close the valve and hold it there.
                y[X] = leg.landing_extension;
                u = 0.0;
                leg_locked = true;
                mode = lg.mode_for(&y, 0.0, u);
            }
            (Phase::Flight, 3) => {
                apex_seen = true;
                cur.apex_time = t;
                cur.apex_height = y[Z] - cur.takeoff_height;
            }
            (Phase::Flight, 1) => {
                // Touchdown: the massless leg takes the body's velocity.
                cur.touchdown_time = Some(t);
                cur.touchdown_velocity = Some(y[VB]);
                y[V] = y[VB];
                y[Z] = y[X];
                phase = Phase::Landing;
                // Closed valve: the accumulator catches the body. Without one, land
                // through the valve to tank.
                u = if sys.accumulator.is_some() {
                    0.0
                } else {
                    -leg.reposition_opening
                };
                mode = lg.mode_for(&y, y[V], u);
                gas_at_touchdown = sys.gas_energy(&core_state(&y, 0.0));
                cur.peak_landing_force = Some(lg.outputs(&y, y[V], mode, u).force);
            }
            (Phase::Landing, 0) => {
                // Bottom of the landing: energy recovered, then the next push.
                y[V] = 0.0;
                y[VB] = 0.0;
                cur.landing_energy_recovered =
                    Some(sys.gas_energy(&core_state(&y, 0.0)) - gas_at_touchdown);
                cur.landing_bottom_extension = Some(y[X]);
                cur.supply_energy = y[ES] - supply_at_push;
                results.push(cur);
                if results.len() as u32 >= hops {
                    break;
                }
                cur.index += 1;
                cur.push_start_time = t;
                cur.touchdown_time = None;
                cur.touchdown_velocity = None;
                cur.peak_landing_force = None;
                cur.landing_energy_recovered = None;
                cur.landing_bottom_extension = None;
                cur.apex_height = 0.0;
                supply_at_push = y[ES];
                phase = Phase::Stance;
                u = opts.valve_opening;
                mode = lg.mode_for(&y, 0.0, u);
                leg_locked = false;
                apex_seen = false;
                if lg.outputs(&y, 0.0, mode, u).net_push <= sys.load.mass * lg.g {
                    break;
                }
            }
            (Phase::Landing, 1) => {
                // Bottomed out: the leg hit its end stop. The run ends here.
                cur.landing_bottom_extension = Some(0.0);
                cur.supply_energy = y[ES] - supply_at_push;
                results.push(cur);
                break;
            }
            _ => {}
        }
        if !vertical && phase == Phase::Flight {
            break;
        }
    }
    if !vertical {
        cur.supply_energy = y[ES] - supply_at_push;
        results.push(cur);
    }
    let body_v = if phase == Phase::Flight { y[VB] } else { y[V] };
    let kinetic = sys.load.kinetic_energy(body_v);
    let potential = sys.load.mass * lg.g * y[Z];
    let gas = sys.gas_energy(&core_state(&y, 0.0));
    let energy = EnergyAudit {
        supply: y[ES],
        tank: y[ET],
        throttling: y[ETH],
        friction: y[EF],
        gas_stored: gas,
        kinetic,
        residual: y[ES] - (y[ET] + y[ETH] + y[EF] + gas + kinetic + potential),
        ..EnergyAudit::default()
    };
    Ok(HopRun {
        hops: results,
        trace,
        energy,
        potential_energy: potential,
        impact_loss: 0.0,
        end_time: t,
    })
}

#[allow(clippy::too_many_arguments)]
fn takeoff(
    lg: &Leg,
    y: &mut St,
    cur: &mut HopResult,
    t: f64,
    reason: TakeoffReason,
    phase: &mut Phase,
    u: &mut f64,
    mode: &mut AccumulatorMode,
    vertical: bool,
    leg_locked: &mut bool,
) {
    cur.takeoff_time = t;
    cur.takeoff_velocity = y[V];
    cur.takeoff_reason = reason;
    cur.takeoff_extension = y[X];
    cur.takeoff_height = y[Z];
    cur.kinetic_energy = lg.sys.load.kinetic_energy(y[V]);
    cur.gas_energy_at_takeoff = lg.sys.gas_energy(&core_state(y, 0.0));
    cur.apex_time = t;
    y[VB] = y[V];
    *phase = Phase::Flight;
    if vertical {
        // Retract the leg to its landing extension during flight. A leg that took off
        // shorter than that is held where it is: extending it could put the foot back on
        // the ground before the apex.
        let dx = lg.leg.landing_extension - y[X];
        *u = if dx >= -1e-12 {
            0.0
        } else {
            -lg.leg.reposition_opening
        };
        *leg_locked = *u == 0.0;
        y[V] = 0.0;
        *mode = lg.mode_for(y, 0.0, *u);
    }
}
