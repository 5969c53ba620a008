//! SVG plots of a run (feature `plots`), drawn with `plotters` and its SVG backend.
//!
//! [`render`] returns the files in memory; the caller decides where they go. The SVG
//! text uses the generic `sans-serif` family, so no font is needed to make it (the
//! viewer picks one); text widths are estimated.
//!
//! | file | content |
//! |---|---|
//! | `states.svg` | every state against `t`, with the reference `y_r(t)` dashed |
//! | `control.svg` | the control input `u(t)` |
//! | `errors.svg` | the error coordinates `z_1..z_n` |
//! | `lyapunov.svg` | `V(t)` on a logarithmic axis; samples with `V <= 0` are left out (the legend says how many) |
//! | `phase.svg` | `n = 2` only: `x_2` against `x_1`, with start and end marked |
//! | `trajectory3d.svg` | `n >= 3` only: the first three states in a projected 3D box |
//! | `estimates.svg` | adaptive runs only: each estimate against `t`, with its true value dashed |
//!
//! In an adaptive run (plant and estimator) `n` counts the plant's states; the estimates
//! appear only in `estimates.svg`, and `V` includes the estimation errors.

use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::output::short;
use super::{LyapunovMetrics, RunInfo, SimError, Trajectory};

/// At most this many points are drawn per series (evenly strided; the last sample is
/// always kept). A smooth run sampled every millisecond loses nothing visible.
pub const MAX_POINTS: usize = 2000;

const SIZE: (u32, u32) = (960, 560);
const SQUARE: (u32, u32) = (800, 720);
const FONT: &str = "sans-serif";

/// A categorical palette (Tableau 10), cycled.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The color of series `i`.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Renders every plot of `traj` as `(file name, SVG text)`, in the order of the table
/// above. Titles name `info.system` and `info.method` (and say when the run was open
/// loop); axes and legends use `info.states` and `info.input`.
///
/// # Errors
///
/// [`SimError::StateNames`] unless `info.states` has `n` entries; [`SimError::Plot`] if
/// plotters fails.
pub fn render(traj: &Trajectory, info: &RunInfo) -> Result<Vec<(String, String)>, SimError> {
    if info.states.len() != traj.n {
        return Err(SimError::StateNames {
            expected: traj.n,
            got: info.states.len(),
        });
    }
    if traj.is_empty() {
        return Ok(Vec::new());
    }
    let p = Plotter::new(traj, info);
    let mut out = vec![
        ("states.svg".to_string(), p.states()?),
        ("control.svg".to_string(), p.control()?),
        ("errors.svg".to_string(), p.errors()?),
        ("lyapunov.svg".to_string(), p.lyapunov()?),
    ];
    if traj.plant_n() == 2 {
        out.push(("phase.svg".to_string(), p.phase()?));
    }
    if traj.plant_n() >= 3 {
        out.push(("trajectory3d.svg".to_string(), p.trajectory3d()?));
    }
    if !traj.estimated.is_empty() {
        out.push(("estimates.svg".to_string(), p.estimates()?));
    }
    Ok(out)
}

/// One line of a time plot.
struct Series {
    label: String,
    color: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

struct Plotter<'a> {
    traj: &'a Trajectory,
    info: &'a RunInfo,
    /// The samples drawn.
    idx: Vec<usize>,
}

/// Maps a plotters error to [`SimError::Plot`].
fn fail<E: std::fmt::Display>(plot: &'static str) -> impl Fn(E) -> SimError {
    move |e| SimError::Plot {
        plot,
        message: e.to_string(),
    }
}

/// `[lo, hi]` of `values`, widened by 5 % (or by 1 around a constant) for margins.
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()) || span == 0.0 {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

/// Tick labels: plain for moderate magnitudes, exponent form otherwise.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.into()
        }
    }
}

/// [`tick`] for an axis spanning `lo..hi`: values that are zero up to the rounding of the
/// axis's own tick arithmetic print as `0` (not `-1.1e-16`).
fn ticker(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let eps = 1e-9 * lo.abs().max(hi.abs());
    move |v: &f64| if v.abs() <= eps { "0".into() } else { tick(v) }
}

/// The label of `10^v` on a log axis: `1e-3` at whole decades, `3.2e-1` between them.
fn decade(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("1e{}", v.round() as i64)
    } else {
        format!("{:.1e}", 10f64.powf(*v))
    }
}

impl<'a> Plotter<'a> {
    fn new(traj: &'a Trajectory, info: &'a RunInfo) -> Plotter<'a> {
        let len = traj.len();
        let stride = len.div_ceil(MAX_POINTS).max(1);
        let mut idx: Vec<usize> = (0..len).step_by(stride).collect();
        if idx.last() != Some(&(len - 1)) {
            idx.push(len - 1);
        }
        Plotter { traj, info, idx }
    }

    /// `"pendulum (backstepping, rk4): what"`, with `open loop` when it was.
    fn title(&self, what: &str) -> String {
        let o = &self.traj.options;
        let lp = if o.open_loop { ", open loop" } else { "" };
        format!(
            "{} ({}, {}{lp}): {what}",
            self.info.system, self.info.method, o.integrator
        )
    }

    fn series(&self, label: String, color: RGBColor, y: impl Fn(usize) -> f64) -> Series {
        Series {
            label,
            color,
            dashed: false,
            points: self.idx.iter().map(|&k| (self.traj.t[k], y(k))).collect(),
        }
    }

    fn states(&self) -> Result<String, SimError> {
        let tr = self.traj;
        let mut s: Vec<Series> = (0..tr.plant_n())
            .map(|i| {
                self.series(self.info.states[i].clone(), color(i), |k| {
                    tr.x[k * tr.n + i]
                })
            })
            .collect();
        let mut r = self.series("reference y_r".into(), BLACK, |k| tr.reference[k]);
        r.dashed = true;
        s.push(r);
        self.time_plot("states", &self.title("states and reference"), "state", &s)
    }

    fn control(&self) -> Result<String, SimError> {
        let tr = self.traj;
        let input = &self.info.input;
        let mut s = [self.series(format!("{input}(t)"), color(0), |k| tr.u[k])];
        if tr.options.sample_period.is_some() {
            // The zero-order hold: a staircase, vertical at each change of the held input.
            let mut points = Vec::with_capacity(2 * s[0].points.len());
            for &(t, u) in &s[0].points {
                if let Some(&(_, prev)) = points.last() {
                    if prev != u {
                        points.push((t, prev));
                    }
                }
                points.push((t, u));
            }
            s[0].points = points;
        }
        self.time_plot(
            "control",
            &self.title(&format!("control input {input}")),
            input,
            &s,
        )
    }

    fn errors(&self) -> Result<String, SimError> {
        let tr = self.traj;
        let s: Vec<Series> = (0..tr.plant_n())
            .map(|i| self.series(format!("z{}", i + 1), color(i), |k| tr.z[k * tr.n + i]))
            .collect();
        self.time_plot("errors", &self.title("error coordinates z_i"), "z_i", &s)
    }

    /// Each estimate of an adaptive run against `t`, with its true value dashed.
    fn estimates(&self) -> Result<String, SimError> {
        let tr = self.traj;
        let m = tr.plant_n();
        let mut s = Vec::new();
        for (j, &truth) in tr.estimated.iter().enumerate() {
            let name = &self.info.states[m + j];
            s.push(self.series(name.clone(), color(j), |k| tr.x[k * tr.n + m + j]));
            let mut line = self.series(format!("true value {}", short(truth)), color(j), |_| truth);
            line.dashed = true;
            s.push(line);
        }
        self.time_plot(
            "estimates",
            &self.title("estimates and true values"),
            "estimate",
            &s,
        )
    }

    fn time_plot(
        &self,
        plot: &'static str,
        caption: &str,
        y_desc: &str,
        series: &[Series],
    ) -> Result<String, SimError> {
        let e = fail(plot);
        let t1 = self
            .traj
            .options
            .t_final
            .max(*self.traj.t.last().unwrap_or(&1.0));
        let (lo, hi) = padded(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
        let (fx, fy) = (ticker(0.0, t1), ticker(lo, hi));
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(&e)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(caption, (FONT, 22))
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..t1, lo..hi)
                .map_err(&e)?;
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc(y_desc)
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(&e)?;
            for s in series {
                let style = s.color.stroke_width(2);
                let anno = if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied(), 9, 6, style))
                        .map_err(&e)?
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))
                        .map_err(&e)?
                };
                if s.dashed {
                    anno.label(s.label.as_str()).legend(move |(x, y)| {
                        DashedPathElement::new([(x, y), (x + 24, y)], 7, 4, style)
                    });
                } else {
                    anno.label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
                }
            }
            let corner = quiet_corner(
                series.iter().flat_map(|s| s.points.iter()),
                (0.0, t1),
                (lo, hi),
            );
            legend(&mut chart, corner).map_err(&e)?;
            root.present().map_err(&e)?;
        }
        Ok(svg)
    }

    fn lyapunov(&self) -> Result<String, SimError> {
        let e = fail("lyapunov");
        let tr = self.traj;
        let t1 = tr.options.t_final.max(*tr.t.last().unwrap_or(&1.0));
        let lm = LyapunovMetrics::compute(&tr.t, &tr.v);
        // Drawn as log10 V on a linear axis labelled in powers of ten (plotters' own log
        // axis drops its tick labels below 1e-14). Contiguous runs of positive samples;
        // non-positive ones have no logarithm and are left out.
        let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut cur = Vec::new();
        for &k in &self.idx {
            if tr.v[k] > 0.0 {
                cur.push((tr.t[k], tr.v[k].log10()));
            } else if !cur.is_empty() {
                runs.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            runs.push(cur);
        }
        let skipped = tr.v.iter().filter(|v| v.is_nan() || **v <= 0.0).count();
        let (mut lo, mut hi) = runs
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        if runs.is_empty() {
            (lo, hi) = (-3.0, 0.0);
        }
        // Whole decades, at least one.
        lo = lo.floor();
        hi = hi.ceil();
        if hi <= lo {
            hi = lo + 1.0;
        }
        let mut label = match lm.first_increase {
            None => "V(t) = ½ Σ z_i², non-increasing".to_string(),
            Some(t) => format!("V(t) = ½ Σ z_i², increases at t = {}", tick(&t)),
        };
        if skipped > 0 {
            label.push_str(&format!(" ({skipped} samples with V ≤ 0 not drawn)"));
        }
        let decades = (hi - lo) as usize;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(&e)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(self.title("Lyapunov function V (log scale)"), (FONT, 22))
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..t1, lo..hi)
                .map_err(&e)?;
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc("V (log scale)")
                .x_label_formatter(&ticker(0.0, t1))
                .y_labels(decades.clamp(2, 12) + 1)
                .y_label_formatter(&decade)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(&e)?;
            let style = color(0).stroke_width(2);
            if runs.is_empty() {
                chart
                    .draw_series(std::iter::once(Text::new(
                        "V(t) <= 0 at every sample: nothing to draw on a log axis",
                        (0.05 * t1, 0.5 * (lo + hi)),
                        (FONT, 18),
                    )))
                    .map_err(&e)?;
            }
            let corner = quiet_corner(runs.iter().flatten(), (0.0, t1), (lo, hi));
            for (j, run) in runs.into_iter().enumerate() {
                let anno = chart.draw_series(LineSeries::new(run, style)).map_err(&e)?;
                if j == 0 {
                    anno.label(label.as_str())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
                }
            }
            legend(&mut chart, corner).map_err(&e)?;
            root.present().map_err(&e)?;
        }
        Ok(svg)
    }

    fn phase(&self) -> Result<String, SimError> {
        let e = fail("phase");
        let tr = self.traj;
        let pts: Vec<(f64, f64)> = self
            .idx
            .iter()
            .map(|&k| (tr.x[k * tr.n], tr.x[k * tr.n + 1]))
            .collect();
        let (x0, x1) = padded(pts.iter().map(|p| p.0));
        let (y0, y1) = padded(pts.iter().map(|p| p.1));
        let names = &self.info.states;
        let (fx, fy) = (ticker(x0, x1), ticker(y0, y1));
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SQUARE).into_drawing_area();
            root.fill(&WHITE).map_err(&e)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(self.title("phase portrait"), (FONT, 22))
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(&e)?;
            chart
                .configure_mesh()
                .x_desc(names[0].as_str())
                .y_desc(names[1].as_str())
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style((FONT, 15))
                .axis_desc_style((FONT, 17))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(&e)?;
            let style = color(0).stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(&e)?
                .label("trajectory")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
            markers(&mut chart, pts[0], pts[pts.len() - 1]).map_err(&e)?;
            let corner = quiet_corner(pts.iter(), (x0, x1), (y0, y1));
            legend(&mut chart, corner).map_err(&e)?;
            root.present().map_err(&e)?;
        }
        Ok(svg)
    }

    fn trajectory3d(&self) -> Result<String, SimError> {
        let e = fail("trajectory3d");
        let tr = self.traj;
        let n = tr.n;
        let plant_n = tr.plant_n();
        let names = &self.info.states;
        // plotters' y axis is the vertical one: draw (x1, x2, x3) as (X, Z, Y) so that the
        // third state points up.
        let pts: Vec<(f64, f64, f64)> = self
            .idx
            .iter()
            .map(|&k| (tr.x[k * n], tr.x[k * n + 2], tr.x[k * n + 1]))
            .collect();
        let (ax, bx) = padded(pts.iter().map(|p| p.0));
        let (ay, by) = padded(pts.iter().map(|p| p.1));
        let (az, bz) = padded(pts.iter().map(|p| p.2));
        let (fx, fy, fz) = (ticker(ax, bx), ticker(ay, by), ticker(az, bz));
        let what = if plant_n == 3 {
            "3D trajectory".to_string()
        } else {
            format!(
                "3D trajectory of ({}, {}, {})",
                names[0], names[1], names[2]
            )
        };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SQUARE).into_drawing_area();
            root.fill(&WHITE).map_err(&e)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(self.title(&what), (FONT, 22))
                .margin(24)
                .build_cartesian_3d(ax..bx, ay..by, az..bz)
                .map_err(&e)?;
            chart.with_projection(|mut p| {
                p.pitch = 0.45;
                p.yaw = 0.65;
                p.scale = 0.8;
                p.into_matrix()
            });
            chart
                .configure_axes()
                .label_style((FONT, 13))
                .x_formatter(&fx)
                .y_formatter(&fy)
                .z_formatter(&fz)
                .light_grid_style(RGBColor(235, 235, 235))
                .max_light_lines(3)
                .draw()
                .map_err(&e)?;
            let style = color(0).stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(&e)?
                .label("trajectory")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
            let (s, f) = (pts[0], pts[pts.len() - 1]);
            chart
                .draw_series(std::iter::once(Circle::new(s, 6, color(2).filled())))
                .map_err(&e)?
                .label("start x(0)")
                .legend(|(x, y)| Circle::new((x + 12, y), 5, color(2).filled()));
            chart
                .draw_series(std::iter::once(Cross::new(f, 7, color(3).stroke_width(3))))
                .map_err(&e)?
                .label("end x(t_final)")
                .legend(|(x, y)| Cross::new((x + 12, y), 5, color(3).stroke_width(3)));
            // plotters' 3D axes have no titles: write each name beside the middle of the
            // box edge that carries the axis's tick labels, pushed outward from the box
            // centre past those labels. For this projection plotters puts the ticks of X
            // on (y min, z max), of Y on (x min, z max) and of Z on (x max, y min).
            let (mx, my, mz) = (0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz));
            let spec = chart.as_coord_spec();
            let centre = spec.translate(&(mx, my, mz));
            let axis_names = [
                (names[0].as_str(), spec.translate(&(mx, ay, bz))),
                (names[2].as_str(), spec.translate(&(ax, my, bz))),
                (names[1].as_str(), spec.translate(&(bx, ay, mz))),
            ];
            let font = (FONT, 19)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            for (name, (px, py)) in axis_names {
                let (dx, dy) = ((px - centre.0) as f64, (py - centre.1) as f64);
                let len = dx.hypot(dy).max(1.0);
                let at = (
                    px + (62.0 * dx / len).round() as i32,
                    py + (62.0 * dy / len).round() as i32,
                );
                root.draw(&Text::new(name.to_string(), at, font.clone()))
                    .map_err(&e)?;
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(&e)?;
            root.present().map_err(&e)?;
        }
        Ok(svg)
    }
}

/// Start and end markers of a 2D trajectory, with legend entries.
fn markers<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    start: (f64, f64),
    end: (f64, f64),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .draw_series(std::iter::once(Circle::new(start, 6, color(2).filled())))?
        .label("start x(0)")
        .legend(|(x, y)| Circle::new((x + 12, y), 5, color(2).filled()));
    chart
        .draw_series(std::iter::once(Cross::new(
            end,
            7,
            color(3).stroke_width(3),
        )))?
        .label("end x(t_final)")
        .legend(|(x, y)| Cross::new((x + 12, y), 5, color(3).stroke_width(3)));
    Ok(())
}

/// The corner of the plot (`x0..x1` × `y0..y1`) that the fewest `points` fall in, where
/// the legend hides the least data: a corner is 40 % of the width by 30 % of the height.
/// Ties go to the upper right, then upper left, lower right, lower left.
fn quiet_corner<'p>(
    points: impl Iterator<Item = &'p (f64, f64)>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let mut count = [0usize; 4];
    for &(x, y) in points {
        let (fx, fy) = ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0));
        let (left, right, low, high) = (fx < 0.4, fx > 0.6, fy < 0.3, fy > 0.7);
        count[0] += usize::from(right && high);
        count[1] += usize::from(left && high);
        count[2] += usize::from(right && low);
        count[3] += usize::from(left && low);
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ][best]
        .clone()
}

/// The legend box at `position`.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.6))
        .label_font((FONT, 15))
        .margin(12)
        .draw()
}
