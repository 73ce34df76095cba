//! The paper's claims (SWIMMER.md §6), each decided by a measure fixed in
//! a claims file before the results were read (`experiments/claims/`):
//! which cells, which algorithm, which statistic and which threshold. The
//! verdict reads only that file and the results, never a number typed by
//! hand.
//!
//! Every comparison is decided on a 95 % percentile-bootstrap interval of
//! the *difference* (or of the statistic compared), seeds resampled within
//! each cell, and has three outcomes:
//!
//! * **holds** — the interval lies wholly on the claim's side;
//! * **does not hold** — it lies wholly on the other side;
//! * **undetermined** — it straddles the boundary, a cell has fewer than
//!   `min_seeds` finished seeds, or an asymptote is read from a curve that
//!   is still rising.
//!
//! A claim with several comparisons holds when all of them hold, does not
//! hold when any does not, and is otherwise undetermined; one whose cells
//! have no results at the budget is "not yet measured".
//!
//! *Comparable* means the difference's interval lies within ±10 % of the
//! first cell's mean (NCAP's); wholly outside it does not hold. *Still
//! rising*: a seed's rise is the mean of its test returns over the last 5 %
//! of its steps minus their mean between 75 % and 85 %; the curve is rising
//! when the interval of the mean rise lies wholly above `rising_min` times
//! the cell's final mean (a curve that gains 0.1 % is flat for any use).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use super::report::{table_text as cell_text, CellReport, Report, SeedData};
use super::stats::{bootstrap_groups, label_seed, mean, std_dev, Estimate};
use super::{ExperimentError, RunConfig};

/// Reports by experiment name.
pub type Reports = BTreeMap<String, Report>;

/// Largest claims file read.
const CLAIMS_LIMIT: u64 = 1 << 20;

/// A verdict.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The measurements support the claim.
    Holds,
    /// They contradict it.
    DoesNotHold,
    /// They cannot tell yet, and why.
    Undetermined(String),
    /// No cell of the claim has results under this budget.
    NotMeasured,
}

impl Verdict {
    fn text(&self) -> String {
        match self {
            Verdict::Holds => "**holds**".into(),
            Verdict::DoesNotHold => "**does not hold**".into(),
            Verdict::Undetermined(why) => format!("**undetermined** ({why})"),
            Verdict::NotMeasured => "not yet measured at this budget".into(),
        }
    }

    /// All hold → holds; any does not → does not; nothing measured → not
    /// measured; otherwise undetermined (the reasons joined).
    fn combine(verdicts: &[Verdict]) -> Verdict {
        if verdicts.contains(&Verdict::DoesNotHold) {
            return Verdict::DoesNotHold;
        }
        if verdicts.is_empty() || verdicts.iter().all(|v| *v == Verdict::NotMeasured) {
            return Verdict::NotMeasured;
        }
        if verdicts.iter().all(|v| *v == Verdict::Holds) {
            return Verdict::Holds;
        }
        let mut why: Vec<String> = Vec::new();
        for v in verdicts {
            let w = match v {
                Verdict::Undetermined(w) => w.clone(),
                Verdict::NotMeasured => "a registered cell is not measured".into(),
                _ => continue,
            };
            if !why.contains(&w) {
                why.push(w);
            }
        }
        Verdict::Undetermined(why.join("; "))
    }
}

/// One checked claim.
#[derive(Debug, Clone)]
pub struct Checked {
    /// Short id, e.g. `C1`.
    pub id: String,
    /// The claim, as SWIMMER.md §6 states it.
    pub claim: String,
    /// The numbers used, one entry per comparison.
    pub evidence: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// The decision rules, fixed in the claims file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    /// Finished seeds a cell needs before it decides anything.
    pub min_seeds: usize,
    /// "Comparable": the difference within this fraction of the first mean.
    pub comparable_within: f64,
    /// A rise below this fraction of the final mean is flat.
    pub rising_min: f64,
    /// Bootstrap resamples.
    pub resamples: usize,
}

/// Which per-seed number a comparison reads.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Statistic {
    /// The return at the initial weights (`final.json`'s initial evaluation).
    Initial,
    /// The final evaluation's mean return.
    Final,
    /// The mean test return over the curve (area ÷ steps).
    Area,
}

impl Statistic {
    fn name(self) -> &'static str {
        match self {
            Statistic::Initial => "initial",
            Statistic::Final => "final",
            Statistic::Area => "area",
        }
    }
}

/// `[experiment, cell]`.
type CellRef = [String; 2];
/// `[experiment, cell a, cell b]`.
type Pair = [String; 3];

/// One registered measure.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Test {
    /// a's statistic above b's in every pair.
    Better {
        /// The statistic.
        statistic: Statistic,
        /// Read at the end of a curve that must have flattened.
        #[serde(default)]
        asymptote: bool,
        /// `[experiment, a, b]`.
        pairs: Vec<Pair>,
    },
    /// a and b within `comparable_within` of a's mean.
    Comparable {
        /// The statistic.
        statistic: Statistic,
        /// Read at the end of a curve that must have flattened.
        #[serde(default)]
        asymptote: bool,
        /// `[experiment, a, b]`.
        pairs: Vec<Pair>,
    },
    /// a below b, by less than `comparable_within` of b's mean.
    SlightlyLower {
        /// The statistic.
        statistic: Statistic,
        /// Read at the end of a curve that must have flattened.
        #[serde(default)]
        asymptote: bool,
        /// `[experiment, a, b]`.
        pairs: Vec<Pair>,
    },
    /// a's standard deviation between seeds below b's.
    LowerSpread {
        /// The statistic.
        statistic: Statistic,
        /// `[experiment, a, b]`.
        pairs: Vec<Pair>,
    },
    /// The range of a's means over cells (algorithms) below b's.
    AlgorithmSpread {
        /// The statistic.
        statistic: Statistic,
        /// Read at the end of a curve that must have flattened.
        #[serde(default)]
        asymptote: bool,
        /// a's cells.
        a: Vec<CellRef>,
        /// b's cells.
        b: Vec<CellRef>,
    },
    /// a's statistic per parameter above `factor` times b's.
    PerParameter {
        /// The factor.
        factor: f64,
        /// The statistic.
        statistic: Statistic,
        /// Read at the end of a curve that must have flattened.
        #[serde(default)]
        asymptote: bool,
        /// `[experiment, a, b]`.
        pairs: Vec<Pair>,
    },
    /// Steps for each mean curve to cover `fraction` of the way from its
    /// initial to its final return; ES's over the RL method's.
    DataRatio {
        /// The fraction of the way.
        fraction: f64,
        /// The ratio that holds, inclusive.
        range: [f64; 2],
        /// ES's population that the measure needs.
        es_population: usize,
        /// The row the verdict is given on: `[ES cell, RL cell]`.
        registered: [CellRef; 2],
        /// Every row shown.
        rows: Vec<[CellRef; 2]>,
    },
    /// Zero-shot transfer swims at every length, and the longest body
    /// above the shortest.
    Transfer {
        /// A mean return every length must pass.
        swims_above: f64,
        /// The cells whose transfer is read (the first with results decides).
        cells: Vec<CellRef>,
    },
}

/// One claim of the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// Short id.
    pub id: String,
    /// The claim.
    pub claim: String,
    /// The paper's words.
    pub paper: String,
    /// Its measures.
    pub tests: Vec<Test>,
}

/// A claims file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Registered {
    /// Always `ncap-claims`.
    pub format: String,
    /// Always 1.
    pub version: u32,
    /// When and how the measures were fixed.
    pub registered: String,
    /// The rules.
    pub rules: Rules,
    /// The claims.
    pub claims: Vec<Claim>,
}

impl Registered {
    /// Read and check a claims file.
    pub fn read(path: &Path) -> Result<Registered, ExperimentError> {
        let p = path.display().to_string();
        let err = |message: String| ExperimentError::File {
            path: p.clone(),
            message,
        };
        let text = crate::files::read_text(path, CLAIMS_LIMIT).map_err(|e| err(e.to_string()))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        let r: Registered = serde_path_to_error::deserialize(de)
            .map_err(|e| err(format!("field `{}`: {}", e.path(), e.inner())))?;
        if r.format != "ncap-claims" || r.version != 1 {
            return Err(err("not an ncap-claims file of version 1".into()));
        }
        let rules = &r.rules;
        if rules.min_seeds < 2
            || !(0.0..1.0).contains(&rules.comparable_within)
            || !(0.0..1.0).contains(&rules.rising_min)
            || !(100..=1_000_000).contains(&rules.resamples)
        {
            return Err(err(
                "rules: min_seeds ≥ 2, comparable_within and rising_min in [0, 1), resamples in 100..=1000000".into(),
            ));
        }
        Ok(r)
    }
}

/// A cell's report, if its experiment has results at this budget.
fn find<'a>(r: &'a Reports, exp: &str, cell: &str) -> Option<&'a CellReport> {
    r.get(exp)?.cell(cell).filter(|c| !c.seeds.is_empty())
}

/// Each finished seed's value of `stat`.
fn values(c: &CellReport, stat: Statistic) -> Vec<f64> {
    let curve_first = |s: &SeedData| s.curve.first().map(|p| p.1);
    match stat {
        Statistic::Final => c.seeds.iter().map(|s| s.result.mean_return).collect(),
        Statistic::Area => c
            .seeds
            .iter()
            .filter(|s| !s.curve.is_empty())
            .map(|s| mean(&s.curve.iter().map(|p| p.1).collect::<Vec<_>>()))
            .collect(),
        Statistic::Initial => {
            let recorded: Option<Vec<f64>> = c
                .seeds
                .iter()
                .map(|s| s.result.initial_mean_return)
                .collect();
            recorded.unwrap_or_else(|| c.seeds.iter().filter_map(curve_first).collect())
        }
    }
}

/// The interval of a seed-resampled statistic of the given cells' values.
fn resampled(
    rules: &Rules,
    label: &str,
    groups: &[Vec<f64>],
    stat: impl Fn(&[Vec<f64>]) -> f64,
) -> Estimate {
    let refs: Vec<&[f64]> = groups.iter().map(Vec::as_slice).collect();
    bootstrap_groups(&refs, rules.resamples, label_seed(label), stat)
}

/// The mean rise over the last part of a cell's curves, and whether it
/// counts as still rising.
fn rise(rules: &Rules, label: &str, c: &CellReport) -> Option<(Estimate, bool)> {
    let end = c
        .seeds
        .iter()
        .filter_map(|s| s.curve.last())
        .map(|p| p.0)
        .fold(0.0, f64::max);
    if end <= 0.0 {
        return None;
    }
    let window = |s: &SeedData, a: f64, b: f64| {
        let v: Vec<f64> = s
            .curve
            .iter()
            .filter(|p| p.0 >= a * end && p.0 <= b * end)
            .map(|p| p.1)
            .collect();
        (!v.is_empty()).then(|| mean(&v))
    };
    let rises: Vec<f64> = c
        .seeds
        .iter()
        .filter_map(|s| Some(window(s, 0.95, 1.0)? - window(s, 0.75, 0.85)?))
        .collect();
    if rises.is_empty() {
        return None;
    }
    let e = resampled(rules, &format!("{label}/rise"), &[rises], |g| mean(&g[0]));
    let floor = rules.rising_min * mean(&values(c, Statistic::Final)).abs();
    Some((e, e.lo > floor))
}

/// `experiment's label` from a `experiment/budget/cell` label.
fn place(label: &str, c: &CellReport) -> String {
    let exp = label.split('/').next().unwrap_or("");
    format!("{exp}'s {}", c.label)
}

/// Why a cell cannot decide, if it cannot (`label` is
/// `experiment/budget/cell`).
fn unusable(rules: &Rules, label: &str, c: &CellReport, asymptote: bool) -> Option<String> {
    if c.seeds.len() < rules.min_seeds {
        return Some(format!(
            "{} has {} of {} seeds",
            place(label, c),
            c.seeds.len(),
            rules.min_seeds
        ));
    }
    if asymptote {
        if let Some((e, true)) = rise(rules, label, c) {
            return Some(format!(
                "{} still rising: +{:.1} [{:.1}, {:.1}] over its last 20 %",
                place(label, c),
                e.mean,
                e.lo,
                e.hi
            ));
        }
    }
    None
}

/// `n = 10` or `n = 10 / 5`.
fn n_of(a: &CellReport, b: &CellReport) -> String {
    let (na, nb) = (a.seeds.len(), b.seeds.len());
    if na == nb {
        format!("n = {na}")
    } else {
        format!("n = {na} / {nb}")
    }
}

fn show(e: &Estimate) -> String {
    e.show()
}

/// Decide one pair with a two-sided rule on the difference's interval:
/// `decide(d) = Some(true/false)` when it lies wholly on one side.
#[allow(clippy::too_many_arguments)]
fn pair(
    rules: &Rules,
    r: &Reports,
    [exp, a, b]: &Pair,
    stat: Statistic,
    asymptote: bool,
    what: &str,
    diff: impl Fn(&[Vec<f64>]) -> f64,
    decide: impl Fn(&Estimate, f64, f64) -> Option<bool>,
) -> (String, Verdict) {
    let (Some(ca), Some(cb)) = (find(r, exp, a), find(r, exp, b)) else {
        return (String::new(), Verdict::NotMeasured);
    };
    let label = format!("{exp}/{}/{a}-{b}/{}", r[exp].budget, stat.name());
    let (va, vb) = (values(ca, stat), values(cb, stat));
    let (ea, eb) = (
        resampled(
            rules,
            &format!("{label}/a"),
            std::slice::from_ref(&va),
            |g| mean(&g[0]),
        ),
        resampled(
            rules,
            &format!("{label}/b"),
            std::slice::from_ref(&vb),
            |g| mean(&g[0]),
        ),
    );
    let d = resampled(rules, &label, &[va, vb], diff);
    let evidence = format!(
        "{exp}: {} {} {} vs {} {}, {what} {} ({})",
        stat.name(),
        ca.label,
        show(&ea),
        cb.label,
        show(&eb),
        show(&d),
        n_of(ca, cb)
    );
    let why = [ca, cb].iter().find_map(|c| {
        unusable(
            rules,
            &format!("{exp}/{}/{}", r[exp].budget, c.name),
            c,
            asymptote,
        )
    });
    let verdict = match (why, decide(&d, ea.mean, eb.mean)) {
        (Some(w), _) => Verdict::Undetermined(w),
        (None, Some(true)) => Verdict::Holds,
        (None, Some(false)) => Verdict::DoesNotHold,
        (None, None) => {
            Verdict::Undetermined(format!("the interval of the {what} straddles the bound"))
        }
    };
    (evidence, verdict)
}

fn diff_of_means(g: &[Vec<f64>]) -> f64 {
    mean(&g[0]) - mean(&g[1])
}

/// Strictly one side of 0: above → true, at or below → false.
fn sign_of(d: &Estimate) -> Option<bool> {
    if d.lo > 0.0 {
        Some(true)
    } else if d.hi <= 0.0 {
        Some(false)
    } else {
        None
    }
}

fn check_test(rules: &Rules, r: &Reports, t: &Test) -> Vec<(String, Verdict)> {
    let w = rules.comparable_within;
    match t {
        Test::Better {
            statistic,
            asymptote,
            pairs,
        } => pairs
            .iter()
            .map(|p| {
                pair(
                    rules,
                    r,
                    p,
                    *statistic,
                    *asymptote,
                    "difference",
                    diff_of_means,
                    |d, _, _| sign_of(d),
                )
            })
            .collect(),
        Test::Comparable {
            statistic,
            asymptote,
            pairs,
        } => pairs
            .iter()
            .map(|p| {
                pair(
                    rules,
                    r,
                    p,
                    *statistic,
                    *asymptote,
                    "difference",
                    diff_of_means,
                    |d, a, _| {
                        let bound = w * a.abs();
                        if d.lo >= -bound && d.hi <= bound {
                            Some(true)
                        } else if d.lo > bound || d.hi < -bound {
                            Some(false)
                        } else {
                            None
                        }
                    },
                )
            })
            .collect(),
        Test::SlightlyLower {
            statistic,
            asymptote,
            pairs,
        } => pairs
            .iter()
            .map(|p| {
                // b − a: above 0 (a lower) and below w·b (only slightly).
                pair(
                    rules,
                    r,
                    p,
                    *statistic,
                    *asymptote,
                    "shortfall",
                    |g| mean(&g[1]) - mean(&g[0]),
                    |d, _, b| {
                        let bound = w * b.abs();
                        if d.lo > 0.0 && d.hi < bound {
                            Some(true)
                        } else if d.hi <= 0.0 || d.lo >= bound {
                            Some(false)
                        } else {
                            None
                        }
                    },
                )
            })
            .collect(),
        Test::LowerSpread { statistic, pairs } => pairs
            .iter()
            .map(|p| {
                pair(
                    rules,
                    r,
                    p,
                    *statistic,
                    false,
                    "difference of the standard deviations between seeds (b − a)",
                    |g| std_dev(&g[1]) - std_dev(&g[0]),
                    |d, _, _| sign_of(d),
                )
            })
            .collect(),
        Test::PerParameter {
            factor,
            statistic,
            asymptote,
            pairs,
        } => pairs
            .iter()
            .map(|p| {
                let params =
                    |c: &str| find(r, &p[0], c).and_then(|c| c.params).unwrap_or(0).max(1) as f64;
                let (pa, pb) = (params(&p[1]), params(&p[2]));
                let f = *factor;
                pair(
                    rules,
                    r,
                    p,
                    *statistic,
                    *asymptote,
                    &format!("(a per parameter) − {f}× (b per parameter)"),
                    move |g| mean(&g[0]) / pa - f * mean(&g[1]) / pb,
                    |d, _, _| sign_of(d),
                )
            })
            .collect(),
        Test::AlgorithmSpread {
            statistic,
            asymptote,
            a,
            b,
        } => vec![spread(rules, r, *statistic, *asymptote, a, b)],
        Test::DataRatio {
            fraction,
            range,
            es_population,
            registered,
            rows,
        } => {
            // Every row is shown; only the registered one decides.
            let mut evidence = Vec::new();
            let mut verdict =
                Verdict::Undetermined("the registered row is not among the rows".into());
            for row in rows {
                let (e, v) = data_ratio(rules, r, row, *fraction, *range, *es_population);
                if row == registered {
                    verdict = v;
                    if !e.is_empty() {
                        evidence.push(format!("{e} (registered)"));
                    }
                } else if !e.is_empty() {
                    evidence.push(e);
                }
            }
            vec![(evidence.join("; "), verdict)]
        }
        Test::Transfer { swims_above, cells } => vec![transfer(rules, r, *swims_above, cells)],
    }
}

/// The range (max − min) of a's cell means below b's.
fn spread(
    rules: &Rules,
    r: &Reports,
    stat: Statistic,
    asymptote: bool,
    a: &[CellRef],
    b: &[CellRef],
) -> (String, Verdict) {
    let cells: Option<Vec<&CellReport>> = a.iter().chain(b).map(|[e, c]| find(r, e, c)).collect();
    let Some(cells) = cells else {
        let any = a.iter().chain(b).any(|[e, c]| find(r, e, c).is_some());
        return (
            String::new(),
            if any {
                Verdict::Undetermined("a registered cell is not measured".into())
            } else {
                Verdict::NotMeasured
            },
        );
    };
    let groups: Vec<Vec<f64>> = cells.iter().map(|c| values(c, stat)).collect();
    let k = a.len();
    let range = |g: &[Vec<f64>]| {
        let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
        m.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - m.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let label = format!("spread/{}", stat.name());
    let d = resampled(rules, &label, &groups, |g| range(&g[k..]) - range(&g[..k]));
    let evidence = format!(
        "range of the {} means over algorithms: {} {:.1}, {} {:.1}; difference {}",
        stat.name(),
        cells[0].label,
        range(&groups[..k]),
        cells[k].label,
        range(&groups[k..]),
        show(&d)
    );
    let why = a.iter().chain(b).zip(&cells).find_map(|([e, _], c)| {
        let budget = r.get(e).map_or("", |x| x.budget.as_str());
        unusable(rules, &format!("{e}/{budget}/{}", c.name), c, asymptote)
    });
    let verdict = match (why, sign_of(&d)) {
        (Some(w), _) => Verdict::Undetermined(w),
        (None, Some(true)) => Verdict::Holds,
        (None, Some(false)) => Verdict::DoesNotHold,
        (None, None) => Verdict::Undetermined("the interval of the difference straddles 0".into()),
    };
    (evidence, verdict)
}

/// First env step at which a mean curve reaches `value`.
fn steps_to_value(c: &CellReport, value: f64) -> Option<f64> {
    c.curve
        .iter()
        .find(|(_, e)| e.mean >= value)
        .map(|(x, _)| *x)
}

/// ES's population in an experiment's cell at the report's budget.
fn es_population(r: &Reports, exp: &str, cell: &str) -> Option<usize> {
    let rep = r.get(exp)?;
    let c = rep.experiment.cell(cell)?;
    match rep.experiment.run_config(c, &rep.budget, 0).ok()? {
        RunConfig::Es(c) => Some(c.population),
        _ => None,
    }
}

/// C3's measure on one row `[ES cell, RL cell]`: the steps each mean curve
/// needs to cover `fraction` of the way from its cell's initial return to
/// its curve's last value, and their ratio.
fn data_ratio(
    rules: &Rules,
    r: &Reports,
    [es, rl]: &[CellRef; 2],
    fraction: f64,
    range: [f64; 2],
    population: usize,
) -> (String, Verdict) {
    let (Some(ce), Some(cr)) = (find(r, &es[0], &es[1]), find(r, &rl[0], &rl[1])) else {
        let any = find(r, &es[0], &es[1]).is_some() || find(r, &rl[0], &rl[1]).is_some();
        let verdict = if any {
            Verdict::Undetermined(format!(
                "{} {} / {} {} not measured",
                es[0], es[1], rl[0], rl[1]
            ))
        } else {
            Verdict::NotMeasured
        };
        return (String::new(), verdict);
    };
    let steps = |c: &CellReport| -> Option<(f64, f64, f64)> {
        let start = mean(&values(c, Statistic::Initial));
        let end = c.curve.last()?.1.mean;
        let target = start + fraction * (end - start);
        Some((start, end, steps_to_value(c, target)?))
    };
    let (Some((s0, s1, se)), Some((r0, r1, sr))) = (steps(ce), steps(cr)) else {
        return (
            format!(
                "{} / {}: a mean curve never covers {:.0} % of its way",
                ce.label,
                cr.label,
                100.0 * fraction
            ),
            Verdict::Undetermined("a curve does not reach its target".into()),
        );
    };
    let ratio = se / sr.max(1.0);
    let evidence = format!(
        "{} {} ({:.1} → {:.1}) {se:.3e} steps vs {} {} ({:.1} → {:.1}) {sr:.3e}: ratio {ratio:.1}",
        es[0], ce.label, s0, s1, rl[0], cr.label, r0, r1
    );
    let pop = es_population(r, &es[0], &es[1]);
    let why = if pop != Some(population) {
        Some(format!(
            "ES runs population {} here, the measure needs the paper's {population}",
            pop.map_or("?".into(), |p| p.to_string())
        ))
    } else {
        [(ce, &es[0]), (cr, &rl[0])].iter().find_map(|(c, e)| {
            let budget = r.get(*e).map_or("", |x| x.budget.as_str());
            unusable(rules, &format!("{e}/{budget}/{}", c.name), c, true)
        })
    };
    let verdict = match why {
        Some(w) => Verdict::Undetermined(w),
        None if (range[0]..=range[1]).contains(&ratio) => Verdict::Holds,
        None => Verdict::DoesNotHold,
    };
    (evidence, verdict)
}

/// C9: every transfer length swims, and the longest body above the shortest.
fn transfer(rules: &Rules, r: &Reports, swims_above: f64, cells: &[CellRef]) -> (String, Verdict) {
    let Some(([exp, name], c)) = cells.iter().find_map(|cr| {
        find(r, &cr[0], &cr[1])
            .filter(|c| !c.transfer.is_empty())
            .map(|c| (cr, c))
    }) else {
        return (String::new(), Verdict::NotMeasured);
    };
    let per_seed = |k: usize| -> Vec<f64> {
        c.seeds
            .iter()
            .filter_map(|s| s.result.transfer.get(k).map(|t| t.1))
            .collect()
    };
    let (short, long) = (&c.transfer[0], &c.transfer[c.transfer.len() - 1]);
    let label = format!("{exp}/{}/{name}/transfer", r[exp].budget);
    let d = resampled(
        rules,
        &label,
        &[per_seed(c.transfer.len() - 1), per_seed(0)],
        diff_of_means,
    );
    let lowest = c
        .transfer
        .iter()
        .map(|t| t.1)
        .min_by(|a, b| a.lo.total_cmp(&b.lo))
        .unwrap_or(short.1);
    let evidence = format!(
        "{exp}: lowest interval over N' {}; N' = {} {} vs N' = {} {}, difference {} (n = {}); uniformly random actions score ≈ 98",
        show(&lowest),
        short.0,
        show(&short.1),
        long.0,
        show(&long.1),
        show(&d),
        c.seeds.len()
    );
    let verdict = if let Some(w) = unusable(rules, &label, c, false) {
        Verdict::Undetermined(w)
    } else if lowest.lo > swims_above && d.lo > 0.0 {
        Verdict::Holds
    } else if c.transfer.iter().any(|t| t.1.hi < swims_above) || d.hi <= 0.0 {
        Verdict::DoesNotHold
    } else {
        Verdict::Undetermined("an interval straddles its bound".into())
    };
    (evidence, verdict)
}

/// Check every registered claim against the reports.
pub fn check(reg: &Registered, r: &Reports) -> Vec<Checked> {
    reg.claims
        .iter()
        .map(|claim| {
            let rows: Vec<(String, Verdict)> = claim
                .tests
                .iter()
                .flat_map(|t| check_test(&reg.rules, r, t))
                .collect();
            let verdicts: Vec<Verdict> = rows.iter().map(|(_, v)| v.clone()).collect();
            let evidence: Vec<String> = rows
                .into_iter()
                .map(|(e, _)| e)
                .filter(|e| !e.is_empty())
                .collect();
            Checked {
                id: claim.id.clone(),
                claim: claim.claim.clone(),
                evidence: evidence.join("; "),
                verdict: Verdict::combine(&verdicts),
            }
        })
        .collect()
}

/// The claims table as Markdown.
pub fn markdown(
    reg: &Registered,
    checked: &[Checked],
    budget: &str,
    commands: &[String],
) -> String {
    let mut s = String::new();
    let rules = &reg.rules;
    let _ = writeln!(s, "# The paper's claims, measured (budget `{budget}`)\n");
    let _ = writeln!(
        s,
        "Verdicts are computed by `ncap experiment claims` from the experiments' results and the \
         measures registered in `experiments/claims/paper.json` ({}). Each comparison is decided on \
         the 95 % percentile-bootstrap interval of the difference, seeds resampled within each cell: \
         **holds** when it lies wholly on the claim's side, **does not hold** when wholly on the other, \
         **undetermined** when it straddles the bound, a cell has fewer than {} finished seeds, or an \
         asymptote is read from a curve still rising (its mean rise over the last 20 % of its steps \
         above {} % of its final return, interval wholly). \"Comparable\" means the difference lies \
         within ±{} % of the first cell's mean.\n",
        cell_text(&reg.registered),
        rules.min_seeds,
        rules.rising_min * 100.0,
        rules.comparable_within * 100.0
    );
    let _ = writeln!(s, "| | claim (SWIMMER.md §6) | measured | verdict |");
    let _ = writeln!(s, "|---|---|---|---|");
    for c in checked {
        let ev = if c.evidence.is_empty() {
            "—".to_owned()
        } else {
            cell_text(&c.evidence)
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            c.id,
            cell_text(&c.claim),
            ev,
            cell_text(&c.verdict.text())
        );
    }
    let _ = writeln!(s, "\nThe paper's words for each claim:\n");
    for c in &reg.claims {
        let _ = writeln!(s, "- {}: \"{}\"", c.id, cell_text(&c.paper));
    }
    let _ = writeln!(s, "\nReproduce:\n\n```sh");
    for c in commands {
        let _ = writeln!(s, "{c}");
    }
    let _ = writeln!(s, "```");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::runner::SeedResult;

    fn rules() -> Rules {
        Rules {
            min_seeds: 5,
            comparable_within: 0.1,
            rising_min: 0.01,
            resamples: 2000,
        }
    }

    /// A seed whose curve runs from `start` to `end` linearly over 100
    /// points and then (when `flat`) stays at `end` for its last half.
    fn seed(seed: u64, final_return: f64, start: f64, end: f64, flat: bool) -> SeedData {
        let curve = (0..=100)
            .map(|i| {
                let x = i as f64 / 100.0;
                let y = if flat {
                    start + (end - start) * (2.0 * x).min(1.0)
                } else {
                    start + (end - start) * x
                };
                (x * 1e6, y)
            })
            .collect();
        SeedData {
            seed,
            result: SeedResult {
                cell: String::new(),
                seed,
                algorithm: crate::experiment::Algorithm::Ppo,
                params: 4,
                env_steps: 1_000_000,
                wall_seconds: 0.0,
                cpu_seconds: None,
                returns: vec![final_return],
                mean_return: final_return,
                transfer: Vec::new(),
                initial_returns: Some(vec![start]),
                initial_mean_return: Some(start),
            },
            curve,
        }
    }

    /// A cell with one seed per final return (spread by ±1 around it).
    fn cell(name: &str, finals: &[f64], flat: bool) -> (String, Vec<SeedData>) {
        let seeds = finals
            .iter()
            .enumerate()
            .map(|(i, &f)| seed(i as u64, f, 100.0, f, flat))
            .collect();
        (name.to_owned(), seeds)
    }

    fn reports(cells: Vec<(String, Vec<SeedData>)>) -> Reports {
        let list: Vec<String> = cells
            .iter()
            .map(|(n, _)| format!(r#"{{"name": "{n}", "label": "{n}", "algorithm": "ppo"}}"#))
            .collect();
        let text = format!(
            r#"{{"name": "g", "title": "t", "seeds": 10, "joints": 5,
                "budgets": {{"quick": {{"note": "n", "ppo": {{"env_steps": 8192}}}}}},
                "cells": [{}]}}"#,
            list.join(", ")
        );
        let experiment = crate::experiment::Experiment::parse(&text, "test").unwrap();
        let none = Estimate {
            n: 0,
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
        let cells = cells
            .into_iter()
            .map(|(name, seeds)| CellReport {
                label: name.clone(),
                name,
                algorithm: crate::experiment::Algorithm::Ppo,
                params: Some(4),
                seeds,
                partial: Vec::new(),
                missing: Vec::new(),
                curve: Vec::new(),
                initial: none,
                final_return: none,
                area: none,
                transfer: Vec::new(),
            })
            .collect();
        let mut r = Reports::new();
        r.insert(
            "g".into(),
            Report {
                experiment,
                budget: "quick".into(),
                seeds: (0..10).collect(),
                cells,
            },
        );
        r
    }

    fn pairs(a: &str, b: &str) -> Vec<Pair> {
        vec![["g".into(), a.into(), b.into()]]
    }

    fn verdict(test: Test, r: &Reports) -> Verdict {
        let reg = Registered {
            format: "ncap-claims".into(),
            version: 1,
            registered: String::new(),
            rules: rules(),
            claims: vec![Claim {
                id: "X".into(),
                claim: "x".into(),
                paper: "x".into(),
                tests: vec![test],
            }],
        };
        check(&reg, r).remove(0).verdict
    }

    fn around(m: f64) -> Vec<f64> {
        (0..10).map(|i| m + (i as f64 - 4.5) / 4.5).collect()
    }

    fn better(asymptote: bool) -> Test {
        Test::Better {
            statistic: Statistic::Final,
            asymptote,
            pairs: pairs("a", "b"),
        }
    }

    fn comparable() -> Test {
        Test::Comparable {
            statistic: Statistic::Final,
            asymptote: true,
            pairs: pairs("a", "b"),
        }
    }

    /// The four paths: holds, does not hold, undetermined for a rising
    /// curve, undetermined for too few seeds; and a straddling interval.
    #[test]
    fn every_verdict_path() {
        let r = reports(vec![
            cell("a", &around(900.0), true),
            cell("b", &around(500.0), true),
        ]);
        assert_eq!(verdict(better(true), &r), Verdict::Holds);
        let r = reports(vec![
            cell("a", &around(500.0), true),
            cell("b", &around(900.0), true),
        ]);
        assert_eq!(verdict(better(true), &r), Verdict::DoesNotHold);
        // b still climbs linearly to the end: an asymptote cannot be read...
        let r = reports(vec![
            cell("a", &around(900.0), true),
            cell("b", &around(500.0), false),
        ]);
        let v = verdict(better(true), &r);
        assert!(
            matches!(&v, Verdict::Undetermined(w) if w.contains("still rising")),
            "{v:?}"
        );
        // ...but a claim that reads no asymptote is decided.
        assert_eq!(verdict(better(false), &r), Verdict::Holds);
        let r = reports(vec![
            cell("a", &around(900.0)[..4], true),
            cell("b", &around(500.0), true),
        ]);
        let v = verdict(better(true), &r);
        assert!(
            matches!(&v, Verdict::Undetermined(w) if w.contains("4 of 5 seeds")),
            "{v:?}"
        );
        // Means 1 apart with a spread of ±1: the interval holds 0.
        let r = reports(vec![
            cell("a", &around(900.5), true),
            cell("b", &around(900.0), true),
        ]);
        assert!(matches!(
            verdict(better(true), &r),
            Verdict::Undetermined(_)
        ));
        // Nothing measured.
        assert_eq!(verdict(better(true), &Reports::new()), Verdict::NotMeasured);
    }

    /// Comparable on the difference's interval: within ±10 % holds, wholly
    /// outside does not, partly outside is undetermined; overlapping
    /// intervals alone (the retired rule) do not make "comparable".
    #[test]
    fn comparable_is_decided_on_the_difference() {
        let r = reports(vec![
            cell("a", &around(900.0), true),
            cell("b", &around(880.0), true),
        ]);
        assert_eq!(verdict(comparable(), &r), Verdict::Holds);
        let r = reports(vec![
            cell("a", &around(900.0), true),
            cell("b", &around(600.0), true),
        ]);
        assert_eq!(verdict(comparable(), &r), Verdict::DoesNotHold);
        // A difference of 90 (10 % of 900) with a wide spread straddles the bound.
        let wide: Vec<f64> = (0..10).map(|i| 810.0 + 40.0 * (i as f64 - 4.5)).collect();
        let r = reports(vec![
            cell("a", &around(900.0), true),
            cell("b", &wide, true),
        ]);
        assert!(matches!(
            verdict(comparable(), &r),
            Verdict::Undetermined(_)
        ));
    }

    #[test]
    fn combining_verdicts() {
        use Verdict::*;
        let u = || Undetermined("x".into());
        assert_eq!(Verdict::combine(&[Holds, Holds]), Holds);
        assert_eq!(Verdict::combine(&[Holds, DoesNotHold, u()]), DoesNotHold);
        assert_eq!(Verdict::combine(&[Holds, u()]), u());
        assert_eq!(Verdict::combine(&[NotMeasured, NotMeasured]), NotMeasured);
        assert!(matches!(
            Verdict::combine(&[Holds, NotMeasured]),
            Undetermined(_)
        ));
    }

    /// The committed claims file parses, every claim has a measure, and
    /// with no results every verdict is "not yet measured".
    #[test]
    fn the_registered_file_reads() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../experiments/claims/paper.json");
        let reg = Registered::read(&path).unwrap();
        assert!(reg.claims.len() >= 13);
        assert!(reg.claims.iter().all(|c| !c.tests.is_empty()));
        let checked = check(&reg, &Reports::new());
        assert!(checked.iter().all(|c| c.verdict == Verdict::NotMeasured));
        assert!(markdown(&reg, &checked, "quick", &[]).contains("not yet measured"));
    }
}
