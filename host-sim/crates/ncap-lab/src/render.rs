//! `ncap render`: a top-down GIF of the swimmer's body and a PNG of every
//! unit's activity over time — the paper's interpretability videos (§4.4) as
//! pictures.

use std::path::Path;

use plotters::prelude::*;

use crate::plot::{ensure_font, err, PlotError, FAMILY};
use crate::recording::Recording;

/// Smallest GIF frame side, pixels.
pub const MIN_SIZE: u32 = 16;
/// Largest GIF frame side, pixels.
pub const MAX_SIZE: u32 = 4096;

/// GIF settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GifConfig {
    /// Frame size in pixels (square).
    pub size: u32,
    /// Draw every `stride`-th control step.
    pub stride: usize,
    /// Half-width of the view around the body's centre, m.
    pub half_view: f64,
}

impl Default for GifConfig {
    fn default() -> Self {
        GifConfig {
            size: 360,
            stride: 2,
            half_view: 0.35,
        }
    }
}

/// The navigate task's fixed view: a square around the whole head trail and
/// the target, with a margin: `(centre x, centre y, half-width)`.
fn navigate_view(rec: &Recording, target: [f64; 2]) -> (f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (target[0], target[0], target[1], target[1]);
    for g in rec.steps.iter().flat_map(|s| s.segments.iter()) {
        for (x, y) in [(g[0], g[1]), (g[2], g[3])] {
            if x.is_finite() && y.is_finite() {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
    }
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + 0.25).max(0.35);
    ((x0 + x1) / 2.0, (y0 + y1) / 2.0, half)
}

/// Draw the recording as an animated GIF, played at real time. The view
/// follows the body's centre; a fixed 0.1 m world grid and the head's trail
/// show the motion. For the navigate task the view is fixed instead, over
/// the whole episode's trail and the target (drawn at its size, green once
/// the nose is inside it), so the approach is visible.
pub fn gif(rec: &Recording, config: &GifConfig, path: &Path) -> Result<(), PlotError> {
    // The GIF encoder takes 16-bit sizes and would panic past them; a frame
    // is size² bytes per step in memory.
    if !(MIN_SIZE..=MAX_SIZE).contains(&config.size) {
        return Err(err(
            path,
            format!(
                "--size {} must lie in {MIN_SIZE}..={MAX_SIZE} pixels",
                config.size
            ),
        ));
    }
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let stride = config.stride.max(1);
        // 0.03 s per control step; GIF delays are in ms.
        let delay = (30 * stride) as u32;
        let root = BitMapBackend::gif(path, (config.size, config.size), delay)
            .map_err(|e| err(path, e))?
            .into_drawing_area();
        let mut trail: Vec<(f64, f64)> = Vec::new();
        let fixed = rec.target.map(|t| navigate_view(rec, t));
        let h = fixed.map_or(config.half_view, |(_, _, h)| h);
        // Grid lines every 0.1 m, or every 0.5 m over a wide view.
        let step = if h > 1.0 { 0.5 } else { 0.1 };
        for (k, s) in rec.steps.iter().enumerate() {
            if let Some(head) = s.segments.first() {
                trail.push((head[2], head[3]));
            }
            if k % stride != 0 {
                continue;
            }
            let n = s.segments.len().max(1) as f64;
            let (cx, cy) = match fixed {
                Some((x, y, _)) => (x, y),
                None => (
                    s.segments.iter().map(|g| (g[0] + g[2]) / 2.0).sum::<f64>() / n,
                    s.segments.iter().map(|g| (g[1] + g[3]) / 2.0).sum::<f64>() / n,
                ),
            };
            root.fill(&RGBColor(18, 40, 64)).map_err(|e| err(path, e))?;
            let mut chart = ChartBuilder::on(&root)
                .margin(0)
                .build_cartesian_2d((cx - h)..(cx + h), (cy - h)..(cy + h))
                .map_err(|e| err(path, e))?;
            // World grid every 0.1 m.
            let grid = RGBColor(40, 70, 100);
            let mut g = ((cx - h) / step).floor() * step;
            while g <= cx + h {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(g, cy - h), (g, cy + h)],
                        grid,
                    )))
                    .map_err(|e| err(path, e))?;
                g += step;
            }
            let mut g = ((cy - h) / step).floor() * step;
            while g <= cy + h {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(cx - h, g), (cx + h, g)],
                        grid,
                    )))
                    .map_err(|e| err(path, e))?;
                g += step;
            }
            let px_per_m = config.size as f64 / (2.0 * h);
            if let Some(t) = rec.target {
                let radius = (crate::swimmer::navigate::TARGET_SIZE * px_per_m)
                    .round()
                    .max(2.0);
                let color = if s.reward >= 1.0 {
                    RGBColor(90, 200, 120)
                } else {
                    RGBColor(200, 80, 80)
                };
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (t[0], t[1]),
                        radius as u32,
                        color.filled(),
                    )))
                    .map_err(|e| err(path, e))?;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    trail.clone(),
                    RGBColor(120, 160, 200).stroke_width(1),
                )))
                .map_err(|e| err(path, e))?;
            // Body: thick capsules, the head in a warmer colour.
            let width = (0.02 * px_per_m).round().max(2.0) as u32;
            for (b, g) in s.segments.iter().enumerate() {
                let color = if b == 0 {
                    RGBColor(250, 170, 60)
                } else {
                    RGBColor(230, 230, 240)
                };
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(g[0], g[1]), (g[2], g[3])],
                        color.stroke_width(width),
                    )))
                    .map_err(|e| err(path, e))?;
            }
            let caption = match s.to_target {
                Some(v) => format!(
                    "t = {:5.2} s   distance {:.2} m   reward {:.2}",
                    s.time,
                    v[0].hypot(v[1]),
                    s.reward
                ),
                None => format!(
                    "t = {:5.2} s   v = {:+.3} m/s   N = {}",
                    s.time,
                    s.forward_speed,
                    rec.scenario.joints()
                ),
            };
            root.draw(&Text::new(
                caption,
                (8, 8),
                (FAMILY, 14).into_font().color(&WHITE),
            ))
            .map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))?;
        }
        Ok(())
    })
}

/// One command signal, read from the commands a step ran with.
type Command = fn(&ncap_core::Commands) -> f32;

/// The value plotted on row `i` (0: oscillator) at one step.
type RowValue = Box<dyn Fn(&crate::recording::StepRecord, usize) -> f64>;

/// Unit activities over time: oscillator, B-neurons (`b^d − b^v`) and
/// muscles (`m^d − m^v`, the action) per module, each module on its own row.
/// For an MLP recording only the actions are drawn.
pub fn activity_png(rec: &Recording, path: &Path) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let n = rec.scenario.joints();
        let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let ncap = rec.steps.first().is_some_and(|s| s.oscillator.is_some());
        let t1 = rec.steps.last().map(|s| s.time).unwrap_or(1.0);
        let panels: Vec<(&str, RowValue)> = if ncap {
            vec![
                (
                    "B-neurons  b^d − b^v  (row 0: oscillator o^d − o^v)",
                    Box::new(|s, i| {
                        if i == 0 {
                            s.oscillator.map(|(d, v)| f64::from(d - v)).unwrap_or(0.0)
                        } else {
                            s.units
                                .get(i - 1)
                                .map(|m| f64::from(m.bd - m.bv))
                                .unwrap_or(0.0)
                        }
                    }),
                ),
                (
                    "muscles  m^d − m^v  (= action)",
                    Box::new(|s, i| {
                        if i == 0 {
                            0.0
                        } else {
                            s.actions.get(i - 1).copied().unwrap_or(0.0)
                        }
                    }),
                ),
            ]
        } else {
            vec![(
                "actions",
                Box::new(|s, i| {
                    if i == 0 {
                        0.0
                    } else {
                        s.actions.get(i - 1).copied().unwrap_or(0.0)
                    }
                }),
            )]
        };
        let areas = root.split_evenly((panels.len(), 1));
        for ((title, value), area) in panels.iter().zip(areas.iter()) {
            let rows = n + 1;
            let mut chart = ChartBuilder::on(area)
                .caption(*title, (FAMILY, 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t1, -1.5..(2.0 * rows as f64 - 0.5))
                .map_err(|e| err(path, e))?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_labels(rows)
                .y_label_formatter(&|y| {
                    let r = (y / 2.0).round() as i64;
                    if r == 0 {
                        "osc".into()
                    } else {
                        format!("module {}", r - 1)
                    }
                })
                .label_style((FAMILY, 13))
                .disable_y_mesh()
                .draw()
                .map_err(|e| err(path, e))?;
            for row in 0..rows {
                let color = Palette99::pick(row).to_rgba();
                let offset = 2.0 * row as f64;
                chart
                    .draw_series(LineSeries::new(
                        rec.steps
                            .iter()
                            .map(|s| (s.time, offset + 0.9 * value(s, row))),
                        color.stroke_width(1),
                    ))
                    .map_err(|e| err(path, e))?;
            }
        }
        root.present().map_err(|e| err(path, e))?;
        Ok(())
    })
}

/// The bearing of the target, degrees: 0 straight ahead, positive to the
/// right (`atan2(right, ahead)` with `right = −x`, `ahead = −y` of
/// `to_target`, the steering law's convention).
pub fn bearing_degrees(to_target: [f64; 2]) -> f64 {
    (-to_target[0]).atan2(-to_target[1]).to_degrees()
}

/// The navigate task's steering over an episode: the target's bearing and
/// distance (top), and the turn and speed commands the steering law sent
/// the circuit (bottom; NCAP recordings only).
pub fn steering_png(rec: &Recording, path: &Path) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        if rec.target.is_none() {
            return Err(err(path, "not a navigate recording (no target)"));
        }
        let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(path, e))?;
        let t1 = rec.steps.last().map(|s| s.time).unwrap_or(1.0);
        let (top, bottom) = root.split_vertically(300);
        let points = |f: &dyn Fn(&crate::recording::StepRecord) -> Option<f64>| {
            rec.steps
                .iter()
                .filter_map(|s| f(s).map(|v| (s.time, v)))
                .collect::<Vec<_>>()
        };
        let bearing = points(&|s| s.to_target.map(bearing_degrees));
        let distance = points(&|s| s.to_target.map(|v| v[0].hypot(v[1])));
        let dmax = distance.iter().map(|p| p.1).fold(0.5, f64::max) * 1.05;
        let mut chart = ChartBuilder::on(&top)
            .caption("target bearing (°, + right) and distance (m)", (FAMILY, 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .right_y_label_area_size(50)
            .build_cartesian_2d(0.0..t1, -180.0..180.0)
            .map_err(|e| err(path, e))?
            .set_secondary_coord(0.0..t1, 0.0..dmax);
        chart
            .configure_mesh()
            .y_desc("bearing (°)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| err(path, e))?;
        chart
            .configure_secondary_axes()
            .y_desc("distance (m)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(LineSeries::new(bearing, BLUE.stroke_width(1)))
            .map_err(|e| err(path, e))?
            .label("bearing")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], BLUE));
        chart
            .draw_secondary_series(LineSeries::new(distance, BLACK.stroke_width(2)))
            .map_err(|e| err(path, e))?
            .label("distance")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], BLACK));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 13))
            .draw()
            .map_err(|e| err(path, e))?;
        let mut chart = ChartBuilder::on(&bottom)
            .caption("commands to the circuit", (FAMILY, 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .right_y_label_area_size(50)
            .build_cartesian_2d(0.0..t1, -0.05..1.05)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| err(path, e))?;
        let series: [(&str, RGBColor, Command); 3] = [
            ("turn right r", RGBColor(220, 60, 60), |c| c.turn_right),
            ("turn left l", RGBColor(40, 150, 60), |c| c.turn_left),
            ("speed s", RGBColor(90, 90, 90), |c| c.speed),
        ];
        for (label, color, value) in series {
            let line = points(&|s| s.commands.as_ref().map(|c| f64::from(value(c))));
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(1)))
                .map_err(|e| err(path, e))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 13))
            .draw()
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
        Ok(())
    })
}
