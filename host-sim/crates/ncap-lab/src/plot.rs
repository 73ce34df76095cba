//! PNG plots (transfer, unit activities, learning curves) with an embedded
//! font, so nothing depends on fonts installed on the machine.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::eval::TransferRow;

/// Draw a trainer's learning curve to `path` (the
/// [`crate::train::run::CurvePlot`] that the CLI and the experiment runner
/// give the trainers): return against environment steps.
pub fn learning_curve(
    path: &std::path::Path,
    title: &str,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Result<(), String> {
    curve_plot(series, title, "environment steps", "episode return", path)
        .map_err(|e| e.to_string())
}

/// DejaVu Sans (free licence, see `assets/DejaVuSans.LICENSE`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// A plot that could not be drawn or written.
#[derive(Debug, Clone, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The output file.
    pub path: String,
    /// What failed.
    pub message: String,
}

/// Why an atomic draw failed: the drawing, or the file handling around it.
enum DrawFailure {
    Plot(PlotError),
    Io(std::io::Error),
}

impl From<std::io::Error> for DrawFailure {
    fn from(e: std::io::Error) -> Self {
        DrawFailure::Io(e)
    }
}

/// Draw `path` atomically (the rules of [`crate::atomic`]): `draw` renders
/// into a temporary file of the same extension, which replaces `path` only
/// when complete, so a killed render leaves the previous image or none.
/// Errors name `path`, not the temporary.
pub(crate) fn atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    // The temporary keeps the extension, which names the format; without
    // one the drawing library would read the temporary's random suffix as
    // an unknown format.
    if path.extension().is_none() {
        return Err(err(
            path,
            "no file extension: name the image's format (.png, or .svg or .gif where drawn)",
        ));
    }
    let temporary = std::cell::RefCell::new(None);
    crate::atomic::write_via(path, |tmp| {
        *temporary.borrow_mut() = Some(tmp.display().to_string());
        draw(tmp).map_err(DrawFailure::Plot)
    })
    .map_err(|f| {
        let mut message = match f {
            DrawFailure::Plot(e) => e.message,
            DrawFailure::Io(e) => e.to_string(),
        };
        // The drawing library names the file it was given, which is the
        // temporary: the reader knows only `path`.
        if let Some(tmp) = temporary.borrow().as_deref() {
            message = message.replace(tmp, &path.display().to_string());
        }
        PlotError {
            path: path.display().to_string(),
            message,
        }
    })
}

/// The font family name every plot uses.
pub const FAMILY: &str = "sans-serif";

/// Register the embedded font once per process.
pub fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
                .map_err(|_| "embedded font is invalid".to_string())
        })
        .clone()
}

pub(crate) fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Figure 6: mean return ± std against body length, with the training length marked.
pub fn transfer_plot(
    rows: &[TransferRow],
    trained_joints: usize,
    title: &str,
    path: &Path,
) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let x0 = rows.iter().map(|r| r.joints).min().unwrap_or(1) as f64 - 0.5;
        let x1 = rows.iter().map(|r| r.joints).max().unwrap_or(1) as f64 + 0.5;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1000.0)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("joints N")
            .y_desc("episode return (max 1000)")
            .label_style((FAMILY, 15))
            .x_labels(rows.len().max(2))
            .x_label_formatter(&|x| format!("{:.0}", x))
            .draw()
            .map_err(|e| err(path, e))?;
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(rows.iter().map(|r| {
                let x = r.joints as f64;
                ErrorBar::new_vertical(
                    x,
                    r.mean_return - r.std_return,
                    r.mean_return,
                    r.mean_return + r.std_return,
                    blue.stroke_width(2),
                    8,
                )
            }))
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.joints as f64, r.mean_return)),
                blue.stroke_width(2),
            ))
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(rows.iter().map(|r| {
                let color = if r.joints == trained_joints {
                    RED
                } else {
                    blue
                };
                Circle::new((r.joints as f64, r.mean_return), 5, color.filled())
            }))
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
        Ok(())
    })
}

/// A learning curve: `(env steps, value)` series with labels.
pub fn curve_plot(
    series: &[(&str, Vec<(f64, f64)>)],
    title: &str,
    x_desc: &str,
    y_desc: &str,
    path: &Path,
) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        // A NaN or ±inf point would make the axes infinite and send the
        // rasteriser into an endless loop: such points are not drawn.
        let finite = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
        let all = series
            .iter()
            .flat_map(|(_, s)| s.iter().filter(|p| finite(p)));
        let (mut x1, mut y0, mut y1) = (1.0f64, 0.0f64, 1.0f64);
        for &(x, y) in all {
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1, y0..(y1 * 1.05))
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FAMILY, 15))
            .x_label_formatter(&|x| format!("{:.2e}", x))
            .draw()
            .map_err(|e| err(path, e))?;
        for (k, (label, s)) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    s.iter().copied().filter(|p| finite(p)),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(path, e))?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 15))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
        Ok(())
    })
}

/// One series of a band plot: `(x, mean, lo, hi)` points and a label.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend label.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// How a band plot draws its x axis and points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandStyle {
    /// Lines with shaded intervals (learning curves).
    Curves,
    /// Markers with interval bars, x on a log₁₀ axis (return against parameters).
    LogPoints,
    /// Markers with interval bars joined by lines (transfer against joints).
    Points,
    /// Lines with shaded intervals, x on a log₁₀ axis (curves of very different budgets).
    LogCurves,
}

/// Mean lines (or markers) with their 95 % intervals, as PNG or SVG by the
/// extension of `path`.
pub fn band_plot(
    series: &[Band],
    title: &str,
    x_desc: &str,
    y_desc: &str,
    style: BandStyle,
    path: &Path,
) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let size = (900, 560);
        if path.extension().is_some_and(|e| e == "svg") {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw_bands(&root, series, title, x_desc, y_desc, style).map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))
        } else {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw_bands(&root, series, title, x_desc, y_desc, style).map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))
        }
    })
}

fn draw_bands<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    series: &[Band],
    title: &str,
    x_desc: &str,
    y_desc: &str,
    style: BandStyle,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let log = matches!(style, BandStyle::LogPoints | BandStyle::LogCurves);
    let fx = |x: f64| if log { x.max(1.0).log10() } else { x };
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 1.0f64);
    for &(x, m, lo, hi) in pts {
        if !fx(x).is_finite() {
            continue;
        }
        x0 = x0.min(fx(x));
        x1 = x1.max(fx(x));
        for v in [m, lo, hi] {
            if v.is_finite() {
                y0 = y0.min(v);
                y1 = y1.max(v);
            }
        }
    }
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    }
    let lines = matches!(style, BandStyle::Curves | BandStyle::LogCurves);
    let pad = if lines { 0.0 } else { 0.5 };
    let (x0, x1) = if x1 > x0 {
        (x0 - pad, x1 + pad)
    } else {
        (x0 - 1.0, x1 + 1.0)
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FAMILY, 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..(y1 + 0.05 * (y1 - y0)))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FAMILY, 15))
        .x_label_formatter(&|x| match style {
            BandStyle::LogPoints => format!("{:.0}", 10f64.powf(*x)),
            BandStyle::LogCurves => format!("{:.0e}", 10f64.powf(*x)),
            BandStyle::Curves => format!("{:.2e}", x),
            BandStyle::Points => format!("{:.0}", x),
        })
        .draw()
        .map_err(e)?;
    for (k, s) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let p: Vec<(f64, f64, f64, f64)> = s
            .points
            .iter()
            .map(|&(x, m, lo, hi)| (fx(x), m, lo, hi))
            // A NaN or ±inf anywhere in a point would send the rasteriser
            // to infinity: such a point is not drawn (readers refuse them
            // before they get here; this is the last guard).
            .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite() && p.3.is_finite())
            .collect();
        if lines {
            let mut outline: Vec<(f64, f64)> = p.iter().map(|&(x, _, lo, _)| (x, lo)).collect();
            outline.extend(p.iter().rev().map(|&(x, _, _, hi)| (x, hi)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.2).filled(),
                )))
                .map_err(e)?;
        } else {
            chart
                .draw_series(p.iter().map(|&(x, _, lo, hi)| {
                    ErrorBar::new_vertical(x, lo, (lo + hi) / 2.0, hi, color.filled(), 8)
                }))
                .map_err(e)?;
            chart
                .draw_series(
                    p.iter()
                        .map(|&(x, m, _, _)| Circle::new((x, m), 5, color.filled())),
                )
                .map_err(e)?;
        }
        let line: Vec<(f64, f64)> = p.iter().map(|&(x, m, _, _)| (x, m)).collect();
        let drawn = if style == BandStyle::LogPoints {
            Vec::new()
        } else {
            line
        };
        chart
            .draw_series(LineSeries::new(drawn, color.stroke_width(2)))
            .map_err(e)?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(e)?;
    Ok(())
}
