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

/// Draw the recording as an animated GIF, played at real time. The view
/// follows the body's centre; a fixed 0.1 m world grid and the head's trail
/// show the motion.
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
        let h = config.half_view;
        for (k, s) in rec.steps.iter().enumerate() {
            if let Some(head) = s.segments.first() {
                trail.push((head[2], head[3]));
            }
            if k % stride != 0 {
                continue;
            }
            let n = s.segments.len().max(1) as f64;
            let cx = s.segments.iter().map(|g| (g[0] + g[2]) / 2.0).sum::<f64>() / n;
            let cy = s.segments.iter().map(|g| (g[1] + g[3]) / 2.0).sum::<f64>() / n;
            root.fill(&RGBColor(18, 40, 64)).map_err(|e| err(path, e))?;
            let mut chart = ChartBuilder::on(&root)
                .margin(0)
                .build_cartesian_2d((cx - h)..(cx + h), (cy - h)..(cy + h))
                .map_err(|e| err(path, e))?;
            // World grid every 0.1 m.
            let grid = RGBColor(40, 70, 100);
            let mut g = ((cx - h) / 0.1).floor() * 0.1;
            while g <= cx + h {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(g, cy - h), (g, cy + h)],
                        grid,
                    )))
                    .map_err(|e| err(path, e))?;
                g += 0.1;
            }
            let mut g = ((cy - h) / 0.1).floor() * 0.1;
            while g <= cy + h {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(cx - h, g), (cx + h, g)],
                        grid,
                    )))
                    .map_err(|e| err(path, e))?;
                g += 0.1;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    trail.clone(),
                    RGBColor(120, 160, 200).stroke_width(1),
                )))
                .map_err(|e| err(path, e))?;
            // Body: thick capsules, the head in a warmer colour.
            let px_per_m = config.size as f64 / (2.0 * h);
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
            root.draw(&Text::new(
                format!(
                    "t = {:5.2} s   v = {:+.3} m/s   N = {}",
                    s.time, s.forward_speed, rec.joints
                ),
                (8, 8),
                (FAMILY, 14).into_font().color(&WHITE),
            ))
            .map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))?;
        }
        Ok(())
    })
}

/// The value plotted on row `i` (0: oscillator) at one step.
type RowValue = Box<dyn Fn(&crate::recording::StepRecord, usize) -> f64>;

/// Unit activities over time: oscillator, B-neurons (`b^d − b^v`) and
/// muscles (`m^d − m^v`, the action) per module, each module on its own row.
/// For an MLP recording only the actions are drawn.
pub fn activity_png(rec: &Recording, path: &Path) -> Result<(), PlotError> {
    crate::plot::atomically(path, |path| {
        ensure_font().map_err(|e| err(path, e))?;
        let n = rec.joints;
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
