//! PNG plots (transfer, unit activities, learning curves) with an embedded
//! font, so nothing depends on fonts installed on the machine.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::eval::TransferRow;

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
}

/// A learning curve: `(env steps, value)` series with labels.
pub fn curve_plot(
    series: &[(&str, Vec<(f64, f64)>)],
    title: &str,
    x_desc: &str,
    y_desc: &str,
    path: &Path,
) -> Result<(), PlotError> {
    ensure_font().map_err(|e| err(path, e))?;
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let all = series.iter().flat_map(|(_, s)| s.iter());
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
            .draw_series(LineSeries::new(s.iter().copied(), color.stroke_width(2)))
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
}
