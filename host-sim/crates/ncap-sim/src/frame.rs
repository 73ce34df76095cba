//! One picture of the swimmer as RGB pixels, from above: what Gymnasium's
//! `render_mode="rgb_array"` returns (`import ncap`).
//!
//! The same scene as `ncap render`'s GIF frames (its colours, 0.1 m world
//! grid, head trail, head drawn warmer, target green once reached), drawn
//! by a few lines of rasterisation rather than the plotting library, so the
//! simulator layer stays free of it and a frame costs about a millisecond.
//! Unlike the GIF, which sees the whole episode first, a live frame only
//! knows the past: the view follows the body's centre, and when navigating
//! it widens to keep the target in sight. There is no caption (no font).

use crate::swimmer::SwimTask;

/// Smallest frame side, pixels.
pub const MIN_SIZE: usize = 16;
/// Largest frame side, pixels.
pub const MAX_SIZE: usize = 4096;

const BACKGROUND: [u8; 3] = [18, 40, 64];
const GRID: [u8; 3] = [40, 70, 100];
const TRAIL: [u8; 3] = [120, 160, 200];
const HEAD: [u8; 3] = [250, 170, 60];
const BODY: [u8; 3] = [230, 230, 240];
const TARGET: [u8; 3] = [200, 80, 80];
const TARGET_REACHED: [u8; 3] = [90, 200, 120];
/// The swimmer's capsule radius (SWIMMER.md §2), m.
const CAPSULE_RADIUS: f64 = 0.01;
/// Half-width of the view around the body's centre, m (as the GIF's).
const HALF_VIEW: f64 = 0.35;

/// A frame size outside `MIN_SIZE..=MAX_SIZE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a frame of {0} pixels: the side must lie in {MIN_SIZE}..={MAX_SIZE}")]
pub struct FrameSizeError(pub usize);

/// What a frame shows: the body, the head's trail, the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene<'a> {
    /// Each body's capsule axis `[x0, y0, x1, y1]`, head body first
    /// ([`body_segments`]).
    pub segments: &'a [[f64; 4]],
    /// The head's past positions, oldest first.
    pub trail: &'a [[f64; 2]],
    /// The target's centre and radius, and whether the nose is inside it.
    pub target: Option<([f64; 2], f64, bool)>,
}

/// Each body's capsule axis in world coordinates, `[x0, y0, x1, y1]` from
/// tail end to head end, head body first: the body's local y axis through
/// its origin, ±0.05 m (half a segment).
pub fn body_segments(task: &SwimTask) -> Vec<[f64; 4]> {
    (1..=task.joints() + 1)
        .filter_map(|b| body_segment(task, b))
        .collect()
}

/// Body `b`'s capsule axis, as [`body_segments`] gives it.
fn body_segment(task: &SwimTask, b: usize) -> Option<[f64; 4]> {
    let d = task.data();
    let p = d.body_xpos(b)?;
    let m = d.body_xmat(b)?;
    let (ux, uy) = (m[1], m[4]);
    Some([
        p[0] + 0.05 * ux,
        p[1] + 0.05 * uy,
        p[0] - 0.05 * ux,
        p[1] - 0.05 * uy,
    ])
}

/// The most trail points a [`Trail`] keeps (an episode has 1 001); past it
/// the older half is dropped, so stepping on past the time limit cannot
/// grow memory without bound.
pub const TRAIL_POINTS: usize = 4096;

/// The head's positions since a reset: the point `ncap render`'s GIF
/// traces (the head body's axis end `[x1, y1]`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trail(Vec<[f64; 2]>);

impl Trail {
    /// Start again from the body's current head position.
    pub fn restart(&mut self, task: &SwimTask) {
        self.0.clear();
        self.extend(task);
    }

    /// Add the head's current position (the head body alone is read).
    pub fn extend(&mut self, task: &SwimTask) {
        if let Some(g) = body_segment(task, 1) {
            if self.0.len() >= TRAIL_POINTS {
                self.0.drain(..TRAIL_POINTS / 2);
            }
            self.0.push([g[2], g[3]]);
        }
    }

    /// The positions, oldest first.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.0
    }
}

/// Draw `task` as it is now, with `trail` (see [`draw`]): its body and,
/// navigating, its target, green once the nose is inside it.
pub fn draw_task(task: &SwimTask, trail: &Trail, size: usize) -> Result<Vec<u8>, FrameSizeError> {
    use crate::swimmer::navigate::TARGET_SIZE;
    use crate::swimmer::Task;
    let segments = body_segments(task);
    let target = (task.task() == Task::Navigate).then(|| {
        let [x, y, _] = task.target();
        let [dx, dy] = task.to_target();
        ([x, y], TARGET_SIZE, dx.hypot(dy) <= TARGET_SIZE)
    });
    let scene = Scene {
        segments: &segments,
        trail: trail.points(),
        target,
    };
    draw(&scene, size)
}

/// The world square a frame shows: `(centre x, centre y, half-width)`.
fn view(scene: &Scene) -> (f64, f64, f64) {
    let ends = scene
        .segments
        .iter()
        .flat_map(|g| [(g[0], g[1]), (g[2], g[3])])
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (x, y) in ends {
        (n, sx, sy) = (n + 1.0, sx + x, sy + y);
    }
    let (cx, cy) = if n > 0.0 {
        (sx / n, sy / n)
    } else {
        (0.0, 0.0)
    };
    match scene.target {
        Some(([tx, ty], r, _)) if tx.is_finite() && ty.is_finite() => {
            let half = ((tx - cx).abs().max((ty - cy).abs()) / 2.0 + r + 0.25).max(HALF_VIEW);
            ((cx + tx) / 2.0, (cy + ty) / 2.0, half)
        }
        _ => (cx, cy, HALF_VIEW),
    }
}

/// Draw `scene` into a `size` × `size` RGB image, rows top to bottom
/// (north up), 3 bytes per pixel: `size² · 3` bytes.
pub fn draw(scene: &Scene, size: usize) -> Result<Vec<u8>, FrameSizeError> {
    if !(MIN_SIZE..=MAX_SIZE).contains(&size) {
        return Err(FrameSizeError(size));
    }
    let mut img = Image {
        size,
        pixels: BACKGROUND.repeat(size * size),
    };
    let (cx, cy, h) = view(scene);
    let px_per_m = size as f64 / (2.0 * h);
    // World point to (column, row) in pixels, as reals.
    let to_px = |x: f64, y: f64| ((x - (cx - h)) * px_per_m, ((cy + h) - y) * px_per_m);

    let step = if h > 1.0 { 0.5 } else { 0.1 };
    let mut g = ((cx - h) / step).floor() * step;
    while g <= cx + h {
        img.column(to_px(g, cy).0, GRID);
        g += step;
    }
    let mut g = ((cy - h) / step).floor() * step;
    while g <= cy + h {
        img.row(to_px(cx, g).1, GRID);
        g += step;
    }
    if let Some(([tx, ty], r, reached)) = scene.target {
        let (c, rw) = to_px(tx, ty);
        let color = if reached { TARGET_REACHED } else { TARGET };
        img.disc(c, rw, (r * px_per_m).max(2.0), color);
    }
    for w in scene.trail.windows(2) {
        let (a, b) = (to_px(w[0][0], w[0][1]), to_px(w[1][0], w[1][1]));
        img.line(a, b, TRAIL);
    }
    for (i, s) in scene.segments.iter().enumerate().rev() {
        let color = if i == 0 { HEAD } else { BODY };
        let (a, b) = (to_px(s[0], s[1]), to_px(s[2], s[3]));
        img.capsule(a, b, (CAPSULE_RADIUS * px_per_m).max(1.0), color);
    }
    Ok(img.pixels)
}

/// A square RGB image being drawn.
struct Image {
    size: usize,
    pixels: Vec<u8>,
}

impl Image {
    fn set(&mut self, col: i64, row: i64, color: [u8; 3]) {
        let n = self.size as i64;
        if (0..n).contains(&col) && (0..n).contains(&row) {
            let at = 3 * (row as usize * self.size + col as usize);
            self.pixels[at..at + 3].copy_from_slice(&color);
        }
    }

    /// The pixels `lo..hi` a span of reals covers, clipped; empty for
    /// non-finite bounds.
    fn span(&self, lo: f64, hi: f64) -> std::ops::Range<i64> {
        if !(lo.is_finite() && hi.is_finite()) {
            return 0..0;
        }
        let n = self.size as f64;
        (lo.floor().max(0.0) as i64)..(hi.ceil().min(n - 1.0) as i64 + 1)
    }

    fn column(&mut self, x: f64, color: [u8; 3]) {
        if x.is_finite() {
            for row in 0..self.size as i64 {
                self.set(x.floor() as i64, row, color);
            }
        }
    }

    fn row(&mut self, y: f64, color: [u8; 3]) {
        if y.is_finite() {
            for col in 0..self.size as i64 {
                self.set(col, y.floor() as i64, color);
            }
        }
    }

    /// Every pixel whose centre lies within `r` of `(c, w)`.
    fn disc(&mut self, c: f64, w: f64, r: f64, color: [u8; 3]) {
        for row in self.span(w - r, w + r) {
            for col in self.span(c - r, c + r) {
                let (dx, dy) = (col as f64 + 0.5 - c, row as f64 + 0.5 - w);
                if dx * dx + dy * dy <= r * r {
                    self.set(col, row, color);
                }
            }
        }
    }

    /// Every pixel whose centre lies within `r` of the segment `a`–`b`.
    fn capsule(&mut self, a: (f64, f64), b: (f64, f64), r: f64, color: [u8; 3]) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for row in self.span(a.1.min(b.1) - r, a.1.max(b.1) + r) {
            for col in self.span(a.0.min(b.0) - r, a.0.max(b.0) + r) {
                let (px, py) = (col as f64 + 0.5, row as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (a.0 + t * dx - px, a.1 + t * dy - py);
                if ex * ex + ey * ey <= r * r {
                    self.set(col, row, color);
                }
            }
        }
    }

    /// A one-pixel line, sampled once per pixel of its longer side; a line
    /// reaching far outside the frame is clipped to the frame's extent
    /// first, so its cost is bounded by the frame, not the distance.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3]) {
        if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
            return;
        }
        let n = self.size as f64;
        let outside = |lo: f64, hi: f64| hi < 0.0 || lo > n;
        if outside(a.0.min(b.0), a.0.max(b.0)) || outside(a.1.min(b.1), a.1.max(b.1)) {
            return;
        }
        let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().min(4.0 * n) as usize;
        for k in 0..=steps {
            let t = if steps == 0 {
                0.0
            } else {
                k as f64 / steps as f64
            };
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            self.set(x.floor() as i64, y.floor() as i64, color);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(img: &[u8], size: usize, col: usize, row: usize) -> [u8; 3] {
        let at = 3 * (row * size + col);
        [img[at], img[at + 1], img[at + 2]]
    }

    #[test]
    fn the_body_is_drawn_where_it_is_head_warmer_north_up() {
        // A straight two-body swimmer along x, head at +x, centred at 0.
        let segments = [[0.1, 0.0, 0.0, 0.0], [0.0, 0.0, -0.1, 0.0]];
        let scene = Scene {
            segments: &segments,
            trail: &[],
            target: None,
        };
        let img = draw(&scene, 140).unwrap();
        assert_eq!(img.len(), 140 * 140 * 3);
        // 0.7 m across 140 px: 200 px/m, centre at pixel 70.
        assert_eq!(pixel(&img, 140, 70 + 10, 70), HEAD);
        assert_eq!(pixel(&img, 140, 70 - 10, 70), BODY);
        assert_eq!(pixel(&img, 140, 75, 45), BACKGROUND);
        // A target north of the body is drawn above it.
        let target = Scene {
            target: Some(([0.0, 0.5], 0.05, false)),
            ..scene
        };
        let img = draw(&target, 140).unwrap();
        let top = (0..70).any(|row| pixel(&img, 140, 70, row) == TARGET);
        let bottom = (70..140).any(|row| pixel(&img, 140, 70, row) == TARGET);
        assert!(top && !bottom);
    }

    #[test]
    fn sizes_and_unstable_states_are_handled() {
        let scene = Scene {
            segments: &[[f64::NAN, 0.0, f64::INFINITY, 1e300]],
            trail: &[[0.0, 0.0], [1e300, -1e300], [f64::NAN, 0.0]],
            target: Some(([f64::NAN, 0.0], 0.05, false)),
        };
        assert!(draw(&scene, 64).is_ok());
        assert_eq!(draw(&scene, 8), Err(FrameSizeError(8)));
        assert_eq!(
            draw(&scene, MAX_SIZE + 1),
            Err(FrameSizeError(MAX_SIZE + 1))
        );
    }
}
