//! PNG figures (plotters): generic line charts, and the paper's Fig. 3, 4, 6, 7 and 8
//! computed from the core. An adapter: it writes files; the physics stays elsewhere.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::model::valve::ServoValve;
use crate::params::actuator::ActuatorParams;
use crate::scenario::jump::simulate;
use crate::scenario::optimize::{optimal_precharge, sweep, OptimizeOptions};
use crate::sim::options::SimOptions;
use crate::sim::outcome::Run;

/// One line on a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
    /// Line width (px).
    pub width: u32,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            dashed: false,
            width: 3,
        }
    }
    /// A 1 px line: plotters draws wide lines with miter joins, which spike at the
    /// near-vertical steps of a trace (pressure jumps at impacts).
    pub fn thin(mut self) -> Self {
        self.width = 1;
        self
    }
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            1.0_f64.max(a.abs() * 0.05)
        };
        (a - d, b + d)
    };
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { pad(x0, x1) };
    (((x0), (x1)), pad(y0, y1))
}

/// Draws `series` as a 1200x800 PNG at `path` with a legend and labelled axes.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), String> {
    line_chart_at(
        path,
        title,
        x_label,
        y_label,
        series,
        SeriesLabelPosition::UpperRight,
    )
}

/// [`line_chart`] with the legend at `legend` (where the curves leave room).
pub fn line_chart_at(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    legend: SeriesLabelPosition,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panel = Panel {
        title,
        x_label,
        y_label,
        series,
        legend,
        shade: &[],
    };
    draw_panel(&root, &panel).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// One chart of a figure: its lines and, behind them, shaded x intervals.
struct Panel<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    legend: SeriesLabelPosition,
    /// x intervals drawn as light bands (flight phases).
    shade: &'a [(f64, f64)],
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// A chart on `area` over x0..x1, y0..y1 with the figures' caption, axes and grid, and
/// `shade`'s x intervals as light bands.
fn framed_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, ("sans-serif", 30))
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(p.x_label)
        .y_desc(p.y_label)
        .axis_desc_style(("sans-serif", 24))
        .label_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(p.shade.iter().map(|&(a, b)| {
            Rectangle::new(
                [(a.max(x0), y0), (b.min(x1), y1)],
                RGBColor(214, 230, 245).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    Ok(chart)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let (x, y) = bounds(p.series);
    let mut chart = framed_chart(area, p, x, y)?;
    for (i, s) in p.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let style = color.stroke_width(s.width);
        let anno = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(
                    s.points.iter().copied(),
                    12,
                    8,
                    style,
                ))
                .map_err(|e| err(&e))?
        } else {
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), style))
                .map_err(|e| err(&e))?
        };
        anno.label(s.label.clone()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 30, y)], color.stroke_width(3))
        });
    }
    chart
        .configure_series_labels()
        .position(p.legend.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 20))
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}

/// A hop sequence's trace (SI), from a simulation or a recorded bag.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HopSeries {
    pub label: String,
    /// s
    pub time: Vec<f64>,
    /// Body height above its start (m).
    pub body_height: Vec<f64>,
    /// Foot height above the ground, body height - leg extension (m).
    pub foot_height: Vec<f64>,
    /// Chamber A, chamber B and gas pressures (Pa).
    pub p_a: Vec<f64>,
    pub p_b: Vec<f64>,
    pub p_gas: Vec<f64>,
    /// The sample is in flight.
    pub flight: Vec<bool>,
}

impl HopSeries {
    /// The trace of a simulated hop run.
    pub fn from_run(label: impl Into<String>, run: &Run) -> Self {
        let t = &run.trace;
        HopSeries {
            label: label.into(),
            time: t.iter().map(|s| s.sample.time).collect(),
            body_height: t.iter().map(|s| s.height).collect(),
            foot_height: t.iter().map(|s| s.height - s.sample.position).collect(),
            p_a: t.iter().map(|s| s.sample.p_a).collect(),
            p_b: t.iter().map(|s| s.sample.p_b).collect(),
            p_gas: t.iter().map(|s| s.sample.p_gas).collect(),
            flight: t
                .iter()
                .map(|s| s.phase == crate::sim::outcome::Phase::Flight)
                .collect(),
        }
    }

    /// Time intervals of the flight phases.
    pub fn flights(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let mut start = None;
        for (k, &f) in self.flight.iter().enumerate() {
            match (f, start) {
                (true, None) => start = Some(self.time[k]),
                (false, Some(a)) => {
                    out.push((a, self.time[k]));
                    start = None;
                }
                _ => {}
            }
        }
        if let (Some(a), Some(&b)) = (start, self.time.last()) {
            out.push((a, b));
        }
        out
    }
}

/// The hop cycle: body and foot heights (mm) over the pressures (bar), flight phases
/// shaded, 1200x1200 PNG at `path`.
pub fn hop_figure(path: &Path, hops: &HopSeries) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, (1200, 1200)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (top, bottom) = root.split_vertically(600);
    let over = |y: &[f64], scale: f64| -> Vec<(f64, f64)> {
        hops.time
            .iter()
            .zip(y)
            .map(|(t, v)| (*t, v * scale))
            .collect()
    };
    let flights = hops.flights();
    let heights = [
        Series::new("body", over(&hops.body_height, 1e3)).thin(),
        Series::new("foot", over(&hops.foot_height, 1e3)).thin(),
    ];
    let title = format!("Hop cycle: {} (flight shaded)", hops.label);
    draw_panel(
        &top,
        &Panel {
            title: &title,
            x_label: "time (s)",
            y_label: "height (mm)",
            series: &heights,
            legend: SeriesLabelPosition::UpperRight,
            shade: &flights,
        },
    )
    .map_err(|e| err(&e))?;
    pressures_panel(&bottom, hops, hops.time.len(), &flights).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The chamber and gas pressures (bar) of the first `upto` samples, flights shaded.
fn pressures_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    hops: &HopSeries,
    upto: usize,
    flights: &[(f64, f64)],
) -> Result<(), String> {
    let over = |y: &[f64]| -> Vec<(f64, f64)> {
        hops.time[..upto]
            .iter()
            .zip(y)
            .map(|(t, v)| (*t, v / BAR))
            .collect()
    };
    let pressures = [
        Series::new("chamber A", over(&hops.p_a)).thin(),
        Series::new("chamber B", over(&hops.p_b)).thin(),
        Series::new("gas", over(&hops.p_gas)).dashed().thin(),
    ];
    draw_panel(
        area,
        &Panel {
            title: "Pressures",
            x_label: "time (s)",
            y_label: "pressure (bar)",
            series: &pressures,
            legend: SeriesLabelPosition::UpperRight,
            shade: flights,
        },
    )
}

/// The drawn leg's geometry (m), as in `urdf/hopper_leg.urdf`: `base_link` to the foot's
/// centre at zero extension, the body box above `base_link`, the barrel below it, the
/// rod above the foot's centre, and the foot's radius.
const URDF_RETRACTED: f64 = 0.2;
const URDF_BODY: f64 = 0.1;
const URDF_BARREL: f64 = 0.15;
const URDF_ROD: f64 = 0.2;
const URDF_FOOT: f64 = 0.025;

/// The leg drawn at `poses` instants of its first hop (push, flight, landing, up to the
/// next push's takeoff), as the URDF's bodies over the ground, above the pressures over
/// the same time; flight shaded. 1200x1200 PNG at `path`.
pub fn leg_poses_figure(path: &Path, hops: &HopSeries, poses: usize) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let (Some(&t0), Some(&t_last)) = (hops.time.first(), hops.time.last()) else {
        return Err(err(&"no samples"));
    };
    let flights = hops.flights();
    let t1 = flights.get(1).map_or(t_last, |f| f.0);
    if t1 <= t0 || poses < 2 {
        return Err(err(&"the trace spans no time"));
    }
    let upto = hops.time.partition_point(|&t| t <= t1);
    let mm = |v: f64| v * 1e3;
    let root = BitMapBackend::new(path, (1200, 1200)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (top, bottom) = root.split_vertically(700);

    // Poses: base_link at z + foot radius + retracted length (the foot's centre is at
    // its height + radius, base_link the retracted length plus the extension above it).
    let z_top = hops.body_height[..upto]
        .iter()
        .fold(0.0_f64, |a, &b| a.max(b));
    let base_of = |z: f64| z + URDF_FOOT + URDF_RETRACTED;
    let y1 = mm(base_of(z_top) + URDF_BODY) + 20.0;
    let title = format!("Leg poses over a hop: {} (flight shaded)", hops.label);
    let frame = Panel {
        title: &title,
        x_label: "time (s)",
        y_label: "height (mm)",
        series: &[],
        legend: SeriesLabelPosition::UpperRight,
        shade: &flights,
    };
    let mut chart = framed_chart(&top, &frame, (t0, t1), (-10.0, y1)).map_err(|e| err(&e))?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(t0, 0.0), (t1, 0.0)],
            BLACK.stroke_width(2),
        )))
        .map_err(|e| err(&e))?;
    let spacing = (t1 - t0) / poses as f64;
    let px = |t: f64, y: f64| chart.backend_coord(&(t, y));
    let foot_px = (px(t0, 0.0).1 - px(t0, mm(URDF_FOOT)).1).abs().max(2);
    let mut shapes: Vec<DynElement<_, (f64, f64)>> = Vec::new();
    for i in 0..poses {
        let t = t0 + (i as f64 + 0.5) * spacing;
        let k = hops.time[..upto].partition_point(|&s| s < t).min(upto - 1);
        let (z, f) = (hops.body_height[k], hops.foot_height[k]);
        let base = base_of(z);
        let foot = f + URDF_FOOT;
        let rect = |w: f64, lo: f64, hi: f64, c: RGBColor| {
            Rectangle::new(
                [
                    (t - w * spacing / 2.0, mm(lo)),
                    (t + w * spacing / 2.0, mm(hi)),
                ],
                c.filled(),
            )
            .into_dyn()
        };
        shapes.push(rect(0.06, foot, foot + URDF_ROD, RGBColor(90, 90, 90)));
        shapes.push(rect(0.2, base - URDF_BARREL, base, RGBColor(31, 119, 180)));
        shapes.push(rect(0.6, base, base + URDF_BODY, RGBColor(150, 150, 150)));
        shapes.push(Circle::new((t, mm(foot)), foot_px, BLACK.filled()).into_dyn());
    }
    chart.draw_series(shapes).map_err(|e| err(&e))?;

    pressures_panel(&bottom, hops, upto, &flights).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

const L_PER_MIN: f64 = 60_000.0;
const BAR: f64 = 1e5;

/// One jump's traces as plain series (SI), from a simulation or a recorded bag.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JumpSeries {
    /// Legend label.
    pub label: String,
    /// s since the jump started
    pub time: Vec<f64>,
    /// load velocity (m/s)
    pub velocity: Vec<f64>,
    /// q_v, q_c, q_a (m^3/s)
    pub q_valve: Vec<f64>,
    pub q_accumulator: Vec<f64>,
    pub q_a: Vec<f64>,
    /// F*v (W)
    pub power: Vec<f64>,
    /// chamber A pressure (Pa)
    pub p_a: Vec<f64>,
    /// (separation time s, takeoff velocity m/s), when known: Fig. 6 draws the free
    /// load at that velocity after it.
    pub takeoff: Option<(f64, f64)>,
    /// W; `None` = the largest traced power
    pub peak_power: Option<f64>,
}

impl JumpSeries {
    /// The traces of a simulated jump.
    pub fn from_jump(label: impl Into<String>, jump: &Run) -> Self {
        let t = &jump.trace;
        let col = |f: fn(&crate::sim::outcome::Sample) -> f64| {
            t.iter().map(|h| f(&h.sample)).collect::<Vec<f64>>()
        };
        let s = &jump.hops[0];
        JumpSeries {
            label: label.into(),
            time: col(|s| s.time),
            velocity: col(|s| s.velocity),
            q_valve: col(|s| s.q_valve),
            q_accumulator: col(|s| s.q_accumulator),
            q_a: col(|s| s.q_a),
            power: col(|s| s.power),
            p_a: col(|s| s.p_a),
            takeoff: Some((s.takeoff_time, s.takeoff_velocity)),
            peak_power: Some(s.peak_power),
        }
    }

    fn xy(&self, x: &[f64], y: &[f64], ys: f64) -> Vec<(f64, f64)> {
        x.iter().zip(y).map(|(a, b)| (*a, b * ys)).collect()
    }

    fn over_time(&self, y: &[f64], scale: f64) -> Vec<(f64, f64)> {
        self.xy(&self.time, y, scale)
    }

    fn peak(&self) -> f64 {
        self.peak_power
            .unwrap_or_else(|| self.power.iter().copied().fold(0.0, f64::max))
    }
}

/// Fig. 4: chamber-A flow against chamber-A pressure, with the fully open valve's limit
/// from `supply` (Pa).
pub fn fig4(
    path: &Path,
    jumps: &[JumpSeries],
    valve: &ServoValve,
    supply: f64,
) -> Result<(), String> {
    let mut series: Vec<Series> = jumps
        .iter()
        .map(|j| {
            let pts = j
                .p_a
                .iter()
                .zip(&j.q_a)
                .map(|(p, q)| (p / BAR, q * L_PER_MIN))
                .collect();
            Series::new(j.label.clone(), pts)
        })
        .collect();
    let limit = (0..=200).map(|k| {
        let p = supply * k as f64 / 200.0;
        (p / BAR, valve.limit_flow(supply, p) * L_PER_MIN)
    });
    series.push(
        Series::new(
            format!("valve limit (fully open, p_s {:.0} bar)", supply / BAR),
            limit.collect(),
        )
        .dashed(),
    );
    line_chart(
        path,
        "Fig. 4  Chamber A flow vs pressure",
        "chamber A pressure p_a (bar)",
        "chamber A flow q_a (L/min)",
        &series,
    )
}

/// Fig. 6: load velocity against time. A separated load keeps its velocity, drawn on to
/// the end of the longest jump.
pub fn fig6(path: &Path, jumps: &[JumpSeries]) -> Result<(), String> {
    let end = |j: &JumpSeries| {
        j.takeoff
            .map_or(0.0, |(t, _)| t)
            .max(j.time.last().copied().unwrap_or(0.0))
    };
    let t_end = jumps.iter().map(end).fold(0.0, f64::max);
    let series: Vec<Series> = jumps
        .iter()
        .map(|j| {
            let mut pts = j.over_time(&j.velocity, 1.0);
            let label = match j.takeoff {
                Some((t, v)) => {
                    pts.push((t, v));
                    pts.push((t_end, v));
                    format!("{} ({v:.3} m/s)", j.label)
                }
                None => j.label.clone(),
            };
            Series::new(label, pts)
        })
        .collect();
    // Velocities rise to the upper right; the lower right stays empty.
    line_chart_at(
        path,
        "Fig. 6  Load velocity",
        "time (s)",
        "load velocity (m/s)",
        &series,
        SeriesLabelPosition::LowerRight,
    )
}

/// Fig. 7: valve, accumulator and chamber-A flows of the first jump, and chamber-A flow
/// of the others.
pub fn fig7(path: &Path, jumps: &[JumpSeries]) -> Result<(), String> {
    let mut series = Vec::new();
    if let Some(first) = jumps.first() {
        series.push(Series::new(
            format!("valve q_v, {}", first.label),
            first.over_time(&first.q_valve, L_PER_MIN),
        ));
        series.push(
            Series::new(
                format!("accumulator q_c, {}", first.label),
                first.over_time(&first.q_accumulator, L_PER_MIN),
            )
            .dashed(),
        );
        series.push(Series::new(
            format!("chamber A q_a, {}", first.label),
            first.over_time(&first.q_a, L_PER_MIN),
        ));
    }
    for j in jumps.iter().skip(1) {
        series.push(
            Series::new(
                format!("chamber A q_a, {}", j.label),
                j.over_time(&j.q_a, L_PER_MIN),
            )
            .dashed(),
        );
    }
    // Flows start spread out and converge to the upper middle; the lower right is empty.
    line_chart_at(
        path,
        "Fig. 7  System flows",
        "time (s)",
        "flow (L/min)",
        &series,
        SeriesLabelPosition::LowerRight,
    )
}

/// Fig. 8: hydraulic power delivered to the piston, F*v.
pub fn fig8(path: &Path, jumps: &[JumpSeries]) -> Result<(), String> {
    let series: Vec<Series> = jumps
        .iter()
        .map(|j| {
            Series::new(
                format!("{} (peak {:.0} W)", j.label, j.peak()),
                j.over_time(&j.power, 1.0),
            )
        })
        .collect();
    line_chart(
        path,
        "Fig. 8  Cylinder power",
        "time (s)",
        "power F*v (W)",
        &series,
    )
}

/// Writes Figs. 4, 6, 7 and 8 of `jumps` into `out`; returns the files.
pub fn jump_figures(
    out: &Path,
    jumps: &[JumpSeries],
    valve: &ServoValve,
    supply: f64,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut files = Vec::new();
    for (name, draw) in [
        ("fig4_flow_vs_pressure.png", 4),
        ("fig6_load_velocity.png", 6),
        ("fig7_flows.png", 7),
        ("fig8_power.png", 8),
    ] {
        let path = out.join(name);
        match draw {
            4 => fig4(&path, jumps, valve, supply)?,
            6 => fig6(&path, jumps)?,
            7 => fig7(&path, jumps)?,
            _ => fig8(&path, jumps)?,
        }
        files.push(path);
    }
    Ok(files)
}

/// Simulates the paper's cases and writes fig3/4/6/7/8 PNGs into `out`.
pub fn paper_figures(
    base: &ActuatorParams,
    opts: &SimOptions,
    volume: Option<f64>,
    precharge: Option<f64>,
    fig3_volumes: &[f64],
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let e = |e: crate::sim::SimError| e.to_string();
    let mut files = Vec::new();

    // Fig. 3: kinetic energy over precharge for each volume.
    let pres: Vec<f64> = (10..=200).map(|b| b as f64 * BAR).collect();
    let grid = sweep(base, fig3_volumes, &pres, opts).map_err(e)?;
    let baseline = crate::scenario::build::Build::actuator_only(base, opts)
        .and_then(|b| crate::scenario::hop::baseline_kinetic_energy(&b))
        .map_err(e)?;
    let mut series: Vec<Series> = fig3_volumes
        .iter()
        .map(|&v| {
            let pts = grid
                .iter()
                .filter(|p| p.volume == v)
                .map(|p| (p.precharge / BAR, p.kinetic_energy))
                .collect();
            Series::new(format!("{:.0} mL", v * 1e6), pts)
        })
        .collect();
    series.push(
        Series::new(
            format!("no accumulator ({baseline:.1} J)"),
            vec![(10.0, baseline), (200.0, baseline)],
        )
        .dashed(),
    );
    let f3 = out.join("fig3_energy_vs_precharge.png");
    line_chart(
        &f3,
        "Fig. 3  Load kinetic energy vs precharge",
        "precharge P0 (bar)",
        "kinetic energy (J)",
        &series,
    )?;
    files.push(f3);

    // Figs. 4, 6, 7, 8: the optimal (or given) precharge against no accumulator.
    let vol = volume.unwrap_or(base.accumulator.volume);
    let p0 = match precharge {
        Some(p) => p,
        None => {
            optimal_precharge(base, vol, opts, &OptimizeOptions::default())
                .map_err(e)?
                .optimal_precharge
        }
    };
    let traced = SimOptions {
        sample_rate: Some(10_000.0),
        ..*opts
    };
    let with = simulate(&base.with_accumulator(vol, p0), &traced).map_err(e)?;
    let without = simulate(&base.without_accumulator(), &traced).map_err(e)?;
    let jumps = [
        JumpSeries::from_jump(format!("{:.0} mL at {:.1} bar", vol * 1e6, p0 / BAR), &with),
        JumpSeries::from_jump("no accumulator", &without),
    ];
    let valve = ServoValve::from(&base.valve);
    files.extend(jump_figures(out, &jumps, &valve, base.supply_pressure)?);
    Ok(files)
}
