//! The two components beyond the paper wired into the compressible model: the
//! accumulator gas's heat exchange with its shell (src/model/gas_heat.rs) and the piston
//! seal's Coulomb/Stribeck friction (src/model/seal_friction.rs). On the default
//! 40 mL / 92.3 bar jump: the energy audit closes with what each books, the limits of each
//! law are reached, and the results converge. Bounds are derived (stated at each test)
//! with the measured figure in a comment; none is a pinned result.

use hopper_actuator::model::P_ATM;
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::scenario::build::LegModel;
use hopper_actuator::scenario::jump::{simulate, simulate_with_baseline};
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::Run;

mod common;
use common::accuracy::{close_over, plausible, within};

fn opts(rtol: f64) -> SimOptions {
    SimOptions {
        rtol,
        stiff_rtol: rtol,
        ..SimOptions::default()
    }
}

/// The compressible model's default jump (40 mL at 92.3 bar).
fn compressible() -> ActuatorParams {
    ActuatorParams {
        fidelity: FidelityParams::compressible(),
        ..ActuatorParams::default()
    }
}

fn run(p: &ActuatorParams, rtol: f64) -> Run {
    simulate(p, &opts(rtol)).unwrap()
}

fn heat(tau: f64) -> ActuatorParams {
    let mut p = compressible();
    p.accumulator.thermal_time_constant = tau;
    p
}

fn seal(coulomb: f64, stribeck: f64) -> ActuatorParams {
    let mut p = compressible();
    p.cylinder.coulomb_friction = coulomb;
    p.cylinder.stribeck_friction = stribeck;
    p
}

/// |residual|/supply of a run.
fn residual(s: &Run) -> f64 {
    (s.energy.residual / s.energy.supply).abs()
}

#[test]
fn each_component_alone_switches_to_the_compressible_model() {
    // Seal friction or heat exchange alone (no fidelity effect) runs the compressible model,
    // which reads the same oil and dead volumes whether compressibility.enabled is set or
    // not: the same run bit for bit as with it.
    for (name, set) in [
        (
            "seal",
            (|p: &mut ActuatorParams| p.cylinder.coulomb_friction = 100.0)
                as fn(&mut ActuatorParams),
        ),
        ("heat", |p| p.accumulator.thermal_time_constant = 2.0),
    ] {
        let mut alone = ActuatorParams::default();
        set(&mut alone);
        assert_eq!(LegModel::of(&alone), LegModel::Compressible, "{name}");
        let mut with = compressible();
        set(&mut with);
        let (a, b) = (run(&alone, 1e-8), run(&with, 1e-8));
        assert_eq!(
            a.hops[0].takeoff_velocity, b.hops[0].takeoff_velocity,
            "{name}"
        );
        assert_eq!(a.energy, b.energy, "{name}");
        assert!(
            a.energy.seal_friction > 0.0 || a.energy.gas_heat > 0.0,
            "{name}"
        );
    }
    // Off, nothing is booked.
    let off = run(&compressible(), 1e-8);
    assert_eq!((off.energy.seal_friction, off.energy.gas_heat), (0.0, 0.0));
    // The cross-field rules still guard the effects that need compressible oil.
    let mut bad = ActuatorParams::default();
    bad.cylinder.coulomb_friction = 100.0;
    bad.fidelity.spool.enabled = true;
    let err = simulate(&bad, &opts(1e-8)).unwrap_err().to_string();
    assert!(err.contains("fidelity.compressibility.enabled"), "{err}");
}

#[test]
fn heat_exchange_energy_balance_closes_with_the_heat_booked() {
    // The adiabatic run closes to 1.1e-9 of the supply at rtol 1e-8 and so do the runs with
    // heat exchange (1.1e-9 each): bound 1e-8. The gas gives heat to the shell while it is
    // compressed (warm) and takes some back while it expands: net > 0, and the gas ends
    // empty below T0 (stored energy m_g*c_v*(T - T0) < 0), less than the heat in magnitude.
    let adiabatic = run(&compressible(), 1e-8);
    within(
        "adiabatic run: energy residual at rtol 1e-8 (of the supply)",
        residual(&adiabatic),
        1e-8,
    );
    let mut last_heat = f64::INFINITY;
    let mut worst: f64 = 0.0;
    for tau in [0.5, 2.0, 10.0] {
        let s = run(&heat(tau), 1e-8);
        eprintln!(
            "tau {tau}: heat {:.4} J, gas {:.4} J, residual {:.2e}",
            s.energy.gas_heat,
            s.energy.gas_stored,
            residual(&s)
        );
        worst = worst.max(residual(&s));
        assert!(s.energy.gas_heat > 0.0 && s.energy.gas_stored < 0.0);
        assert!(-s.energy.gas_stored < s.energy.gas_heat);
        // Over a jump much shorter than tau the heat goes as 1/tau (4.78, 1.26, 0.256 J).
        assert!(s.energy.gas_heat < last_heat);
        last_heat = s.energy.gas_heat;
        assert!(s.hops[0].kinetic_energy < adiabatic.hops[0].kinetic_energy);
    }
    within(
        "heat exchange: energy residual at rtol 1e-8, worst of 3 (of the supply)",
        worst,
        1e-8,
    );
}

#[test]
fn long_time_constant_is_the_adiabatic_gas_on_absolute_pressure() {
    // tau -> inf is the adiabatic gas, (p + p_atm)*V^n = (P0 + p_atm)*V0^n, where the
    // switch "off" is the paper's P*V^n = P0*V0^n on gauge pressure. They differ by the
    // atmosphere only: at a gas volume V by dp = p_atm*((V0/V)^n - 1), so the gas returns
    // about dp(V_min)*dV_max more or less work over the stroke (dV_max = the peak oil
    // volume; the stiffer gas also takes less oil, so the sign is not fixed): measured
    // dKE = -0.045 J against the bound 0.125 J, the takeoff velocity -1.7e-4 relative, the
    // peak gas pressure +0.17 bar against dp(V_min) = 0.23 bar.
    let off = run(&compressible(), 1e-10);
    let long = run(&heat(1e9), 1e-10);
    let longer = run(&heat(1e12), 1e-10);
    // The limit exists: heat ~t/tau.
    close_over(
        "kinetic energy at tau 1e9 s against 1e12 s (of the adiabatic one's)",
        long.hops[0].kinetic_energy,
        longer.hops[0].kinetic_energy,
        off.hops[0].kinetic_energy,
        1e-11,
    );
    // Measured 9.6e-13 and 2.6e-9 J.
    close_over(
        "heat at tau 1e9 s (J)",
        long.energy.gas_heat,
        0.0,
        1.0,
        3e-8,
    );
    let n = compressible().accumulator.polytropic_index;
    let v0 = compressible().accumulator.volume;
    let v_min = v0 - off.peak_oil_volume;
    let dp = P_ATM * ((v0 / v_min).powf(n) - 1.0);
    let bound = dp * off.peak_oil_volume;
    let dke = long.hops[0].kinetic_energy - off.hops[0].kinetic_energy;
    let dpeak = long.hops[0].peak_gas_pressure - off.hops[0].peak_gas_pressure;
    eprintln!(
        "tau inf: dKE {dke:.4} J (bound {bound:.4} J), dpeak {:.3} bar (dp {:.3} bar), \
         dv {:.2e}",
        dpeak / 1e5,
        dp / 1e5,
        long.hops[0].takeoff_velocity / off.hops[0].takeoff_velocity - 1.0
    );
    within(
        "tau -> inf: |dKE| against the atmosphere's share (of that share)",
        dke.abs() / bound,
        1.0,
    );
    // The stiffer gas peaks higher by about dp (the peak volume moves a little too).
    assert!(dpeak > 0.0, "{dpeak} vs {dp}");
    close_over(
        "tau -> inf: peak gas pressure rise against dp(V_min) (of dp)",
        dpeak,
        dp,
        dp,
        0.5,
    );
}

#[test]
fn short_time_constant_approaches_the_isothermal_gas() {
    // tau -> 0 is the isothermal gas (p + p_atm)*V = (P0 + p_atm)*V0; the polytrope with
    // n = 1 is P*V = P0*V0 on gauge pressure: again they differ by the atmosphere,
    // p_atm*(V0/V - 1), at most dp(V_min)*dV_max in work. The heat tends to 0 (reversible).
    let mut iso = compressible();
    iso.accumulator.polytropic_index = 1.0;
    let iso = run(&iso, 1e-9);
    let adiabatic = run(&compressible(), 1e-9);
    let v0 = compressible().accumulator.volume;
    let v_min = v0 - iso.peak_oil_volume;
    let bound = P_ATM * (v0 / v_min - 1.0) * iso.peak_oil_volume;
    let mut last = f64::INFINITY;
    let mut worst: f64 = 0.0;
    for tau in [1e-2, 1e-3, 1e-4] {
        let s = run(&heat(tau), 1e-9);
        let d = (s.hops[0].kinetic_energy - iso.hops[0].kinetic_energy).abs();
        eprintln!(
            "tau {tau}: KE {:.4} (iso {:.4}, adiabatic {:.4}), |dKE| {d:.2e} (bound {bound:.2e}), \
             heat {:.3e} J, residual {:.1e}",
            s.hops[0].kinetic_energy,
            iso.hops[0].kinetic_energy,
            adiabatic.hops[0].kinetic_energy,
            s.energy.gas_heat,
            residual(&s)
        );
        worst = worst.max(residual(&s));
        assert!(s.energy.gas_heat < last);
        last = s.energy.gas_heat;
        // tau = 10 ms is near the push's own time scale: the most hysteresis (17 J of
        // heat, KE below the adiabatic run's); at 0.1 ms the isothermal gas to within the
        // atmosphere's share (measured 0.053 J against 0.100 J).
        if tau == 1e-4 {
            within(
                "tau 0.1 ms: |dKE| against the isothermal gas (of the atmosphere's share)",
                d / bound,
                1.0,
            );
        }
    }
    within(
        "short tau: energy residual at rtol 1e-9, worst of 3 (of the supply)",
        worst,
        8e-10,
    );
}

#[test]
fn heat_exchange_converges_in_tolerance() {
    // The takeoff velocity at rtol 1e-6, 1e-8 against 1e-10: the error falls with the
    // tolerance (measured 7.9e-7, 3.5e-9).
    let p = heat(2.0);
    let reference = run(&p, 1e-10).hops[0].takeoff_velocity;
    let e6 = (run(&p, 1e-6).hops[0].takeoff_velocity / reference - 1.0).abs();
    let e8 = (run(&p, 1e-8).hops[0].takeoff_velocity / reference - 1.0).abs();
    eprintln!("heat convergence: {e6:.2e} {e8:.2e}");
    assert!(e8 < e6, "{e6:e} {e8:e}");
    within(
        "heat exchange: takeoff velocity at rtol 1e-8 against 1e-10 (relative)",
        e8,
        4e-8,
    );
}

#[test]
fn seal_friction_energy_balance_and_takeoff() {
    // Well above v_eps the seal force is F_c (+ a Stribeck excess that has decayed within
    // the first few v_s = 10 mm/s), so it dissipates F_c*x_sep to within the travel at low
    // speed (measured: 3.7e-7 of F_c*x_sep without the Stribeck term). The audit closes
    // with it booked (1.2e-9, 1.4e-9).
    // The takeoff energy drops by at most F_c*x_sep: with the hydraulic force unchanged it
    // would be that; the slower push throttles less at the valve and draws more from the
    // supply, which gives back part of it (measured 29 %): the drop is of the same order,
    // between a tenth of F_c*x_sep and F_c*x_sep.
    let base = run(&compressible(), 1e-8);
    let (mut worst, mut coulomb): (f64, f64) = (0.0, 0.0);
    for (fc, fst) in [(50.0, 0.0), (200.0, 0.0), (200.0, 100.0)] {
        let s = run(&seal(fc, fst), 1e-8);
        let w = fc * s.hops[0].takeoff_extension;
        let dke = base.hops[0].kinetic_energy - s.hops[0].kinetic_energy;
        eprintln!(
            "seal {fc} {fst}: booked {:.4} J, F_c*x {w:.4} J, dKE {dke:.4} J ({:.3}), \
             dsupply {:.4} J, dthrottling {:.4} J, residual {:.1e}",
            s.energy.seal_friction,
            dke / w,
            s.energy.supply - base.energy.supply,
            s.energy.throttling - base.energy.throttling,
            residual(&s)
        );
        worst = worst.max(residual(&s));
        let excess = fst * 0.05; // at most F_st over a few v_s worth of travel (< 5 cm)
        if fst == 0.0 {
            coulomb = coulomb.max((s.energy.seal_friction / w - 1.0).abs());
        } else {
            plausible(
                "seal friction with a Stribeck excess over F_c*x",
                s.energy.seal_friction / w,
                0.99,
                1.01 + excess / w,
            );
        }
        plausible("dKE over F_c*x", dke / w, 0.1, 1.0);
    }
    within(
        "seal friction: energy residual at rtol 1e-8, worst of 3 (of the supply)",
        worst,
        1e-8,
    );
    within(
        "Coulomb seal friction booked against F_c*x (relative)",
        coulomb,
        4e-6,
    );
}

#[test]
fn seal_smoothing_refinement_converges() {
    // tanh(v/v_eps) -> sign(v): the kinetic energy converges as v_eps halves, to first
    // order (measured differences 3.8, 1.9, 1.0 mJ of 130 J for v_eps = 4, 2, 1, 0.5 mm/s:
    // first order, not the v_eps^2 that the tanh's deficit during the acceleration alone
    // would give).
    let mut kes = Vec::new();
    for eps in [4e-3, 2e-3, 1e-3, 5e-4] {
        let mut p = seal(200.0, 0.0);
        p.cylinder.friction_smoothing_velocity = eps;
        kes.push(run(&p, 1e-10).hops[0].kinetic_energy);
    }
    let d: Vec<f64> = kes.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    eprintln!("seal smoothing: {kes:?} differences {d:?}");
    assert!(d[1] < 0.7 * d[0] && d[2] < 0.7 * d[1], "{d:?}");
    within(
        "seal smoothing: kinetic energy change, v_eps 1 -> 0.5 mm/s (relative)",
        d[2] / kes[3],
        8e-5,
    );
}

#[test]
fn work_amplification_with_both_components() {
    // Both on at once: the audit closes and the amplification stays above 1 (the
    // accumulator still pays off) and below the component-free jump's.
    let mut p = heat(2.0);
    p.cylinder.coulomb_friction = 100.0;
    p.cylinder.stribeck_friction = 50.0;
    let r = simulate_with_baseline(&p, &opts(1e-8)).unwrap();
    let s = &r;
    let free = simulate_with_baseline(&compressible(), &opts(1e-8)).unwrap();
    within(
        "heat and seal: energy residual at rtol 1e-8 (of the supply)",
        residual(s),
        1e-8,
    );
    assert!(s.energy.seal_friction > 0.0 && s.energy.gas_heat > 0.0);
    assert!(r.work_amplification(0) > 1.0 && r.work_amplification(0) < free.work_amplification(0));
}
