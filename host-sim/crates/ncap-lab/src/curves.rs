//! Learning curves of training runs: the test return against environment
//! steps from each run's `metrics.csv`, labelled from its `weights.json`, on
//! one plot. ES, PPO and DDPG write the same two columns, so any mix of runs
//! shares one env-steps axis.

use std::path::Path;

use crate::weights_file::WeightsFile;

/// One run's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct RunCurve {
    /// e.g. `PPO · NCAP shared/constrained (4 params)`.
    pub label: String,
    /// `(env_steps, test return)` in file order.
    pub points: Vec<(f64, f64)>,
}

/// Why a run could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CurveError {
    /// Reading a file failed.
    #[error("{path}: {message}")]
    Read {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// The weights file.
    #[error(transparent)]
    Weights(#[from] crate::weights_file::WeightsFileError),
    /// Plotting.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

/// The algorithm that trained a weights file, upper case (`ES` for files
/// from before the field existed: only ES wrote them).
pub fn algorithm(file: &WeightsFile) -> String {
    file.provenance
        .algorithm
        .clone()
        .unwrap_or_else(|| "es".into())
        .to_uppercase()
}

/// The `(env_steps, eval_return)` columns of a metrics CSV.
pub fn read_metrics(path: &Path) -> Result<Vec<(f64, f64)>, CurveError> {
    let err = |message: String| CurveError::Read {
        path: path.display().to_string(),
        message,
    };
    let text = crate::files::read_text(path, crate::files::RESULT_LIMIT)
        .map_err(|e| err(e.to_string()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| err(format!("no `{name}` column")))
    };
    let (xs, ys) = (col("env_steps")?, col("eval_return")?);
    lines
        .enumerate()
        .map(|(k, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let get = |i: usize| -> Result<f64, CurveError> {
                let v: f64 = f
                    .get(i)
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| err(format!("line {}: bad number", k + 2)))?;
                // A trainer never logs a non-finite test return or step: a
                // file that holds one was not written by a run.
                if !v.is_finite() {
                    return Err(err(format!(
                        "line {}: `{}` is {v}, not a finite number",
                        k + 2,
                        header.get(i).copied().unwrap_or("?")
                    )));
                }
                Ok(v)
            };
            Ok((get(xs)?, get(ys)?))
        })
        .collect()
}

/// Read the run in `dir` (`metrics.csv` and `weights.json`).
pub fn load(dir: &Path) -> Result<RunCurve, CurveError> {
    let points = read_metrics(&dir.join("metrics.csv"))?;
    let (file, policy) = WeightsFile::load(&dir.join("weights.json"))?;
    let label = format!("{} · {}", algorithm(&file), policy.label());
    Ok(RunCurve { label, points })
}

/// Draw the curves on one env-steps axis (logarithmic with `log_x`, for
/// budgets of different orders, e.g. ES's 5e7 against PPO's 5e6 steps).
pub fn plot(runs: &[RunCurve], title: &str, log_x: bool, out: &Path) -> Result<(), CurveError> {
    if log_x {
        let bands: Vec<crate::plot::Band> = runs
            .iter()
            .map(|r| crate::plot::Band {
                label: r.label.clone(),
                points: r
                    .points
                    .iter()
                    .filter(|p| p.0 > 0.0)
                    .map(|&(x, y)| (x, y, y, y))
                    .collect(),
            })
            .collect();
        crate::plot::band_plot(
            &bands,
            title,
            "environment steps (log scale)",
            "episode return",
            crate::plot::BandStyle::LogCurves,
            out,
        )?;
        return Ok(());
    }
    let series: Vec<(&str, Vec<(f64, f64)>)> = runs
        .iter()
        .map(|r| (r.label.as_str(), r.points.clone()))
        .collect();
    crate::plot::curve_plot(&series, title, "environment steps", "episode return", out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A metrics file holding `inf` or `NaN` is refused with the line and
    /// column named (it used to send the plot into an endless loop); a
    /// curve given such a point directly is drawn without it, and returns.
    #[test]
    fn non_finite_returns_are_refused_or_skipped() {
        let dir = std::env::temp_dir().join(format!("ncap-curves-inf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("metrics.csv");
        for bad in ["inf", "-inf", "NaN"] {
            std::fs::write(
                &csv,
                format!("env_steps,eval_return\n0,10.5\n20000,{bad}\n"),
            )
            .unwrap();
            let e = read_metrics(&csv).unwrap_err().to_string();
            assert!(e.contains("line 3") && e.contains("eval_return"), "{e}");
        }
        let runs = [RunCurve {
            label: "x".into(),
            points: vec![
                (0.0, 1.0),
                (1.0, f64::INFINITY),
                (2.0, f64::NAN),
                (3.0, 4.0),
            ],
        }];
        for log_x in [false, true] {
            plot(&runs, "t", log_x, &dir.join(format!("c{log_x}.png"))).unwrap();
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
