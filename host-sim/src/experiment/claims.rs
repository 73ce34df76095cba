//! The paper's claims (SWIMMER.md §6), each checked against the measured
//! results: a verdict computed from the means and 95 % intervals, never
//! typed by hand.
//!
//! Rules: "A is better than B" holds when A's interval lies entirely above
//! B's and does not hold otherwise; "comparable" holds when the intervals
//! overlap or the means are within 10 %; a claim whose cells have no
//! finished seed under the budget is "not yet measured". The evidence
//! column shows the numbers the verdict used.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::report::{CellReport, Report};
use super::stats::Estimate;

/// A verdict.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The measurements support the claim.
    Holds,
    /// They do not.
    DoesNotHold,
    /// Not measured under this budget (cells missing or without finished seeds).
    NotMeasured,
}

impl Verdict {
    fn text(&self) -> &'static str {
        match self {
            Verdict::Holds => "**holds**",
            Verdict::DoesNotHold => "**does not hold**",
            Verdict::NotMeasured => "not yet measured at this budget",
        }
    }
}

/// One checked claim.
#[derive(Debug, Clone)]
pub struct Checked {
    /// Short id, e.g. `C1`.
    pub id: &'static str,
    /// The claim, as SWIMMER.md §6 states it.
    pub claim: &'static str,
    /// The numbers used.
    pub evidence: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// Reports by experiment name.
pub type Reports = BTreeMap<String, Report>;

/// Finished seeds a cell needs before a claim uses it: the interval of
/// one seed is a point and of two is the pair itself, neither says how the
/// next seed would land (a grid started at a new budget has such cells).
pub const MIN_SEEDS: usize = 3;

/// A cell with at least [`MIN_SEEDS`] finished seeds.
fn cell<'a>(r: &'a Reports, experiment: &str, name: &str) -> Option<&'a CellReport> {
    r.get(experiment)?
        .cell(name)
        .filter(|c| c.final_return.n >= MIN_SEEDS)
}

/// Seeds behind each side of a comparison: a verdict on unequal or few
/// seeds must say so.
fn n_of(a: &CellReport, b: &CellReport) -> String {
    let (na, nb) = (a.final_return.n, b.final_return.n);
    if na == nb {
        format!("n = {na}")
    } else {
        format!("n = {na} / {nb}")
    }
}

fn comparable(a: &Estimate, b: &Estimate) -> bool {
    a.overlaps(b) || (a.mean - b.mean).abs() <= 0.1 * a.mean.abs().max(b.mean.abs())
}

/// "A above B" on `pick` for each (experiment, a, b); evidence lines.
fn above_all(
    r: &Reports,
    pairs: &[(&str, &str, &str)],
    what: &str,
    pick: fn(&CellReport) -> Estimate,
) -> (String, Verdict) {
    let mut evidence = Vec::new();
    let mut all = true;
    let mut any = false;
    for &(exp, a, b) in pairs {
        let (Some(ca), Some(cb)) = (cell(r, exp, a), cell(r, exp, b)) else {
            continue;
        };
        any = true;
        let (ea, eb) = (pick(ca), pick(cb));
        all &= ea.above(&eb);
        evidence.push(format!(
            "{exp}: {what} {} {} vs {} {} ({})",
            ca.label,
            ea.show(),
            cb.label,
            eb.show(),
            n_of(ca, cb)
        ));
    }
    let verdict = match (any, all) {
        (false, _) => Verdict::NotMeasured,
        (true, true) => Verdict::Holds,
        (true, false) => Verdict::DoesNotHold,
    };
    (evidence.join("; "), verdict)
}

/// First env step at which a mean curve reaches `value`.
fn steps_to_value(c: &CellReport, value: f64) -> Option<f64> {
    c.curve
        .iter()
        .find(|(_, e)| e.mean >= value)
        .map(|(x, _)| *x)
}

/// C3's measurement: the steps ES's and PPO's mean curves need to reach
/// half the way from the untrained return (PPO's first test) to the lower
/// of their last values, and the verdict on their ratio; `None` when a
/// curve is empty or never gets there.
fn data_ratio(es: &CellReport, ppo: &CellReport) -> Option<(String, Verdict)> {
    let lower_final = es.curve.last()?.1.mean.min(ppo.curve.last()?.1.mean);
    let start = ppo.initial.mean;
    let target = start + 0.5 * (lower_final - start);
    let (a, b) = (steps_to_value(es, target)?, steps_to_value(ppo, target)?);
    let ratio = a / b.max(1.0);
    let evidence = format!(
        "steps for the mean curve to reach {target:.1} (half way from the untrained {start:.1} to the lower final {lower_final:.1}): ES {a:.3e}, PPO {b:.3e}, ratio {ratio:.1}"
    );
    let verdict = if (3.0..=30.0).contains(&ratio) {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    Some((evidence, verdict))
}

/// Check every claim.
pub fn check(r: &Reports) -> Vec<Checked> {
    let mut out = Vec::new();
    let initial = |c: &CellReport| c.initial;
    let fin = |c: &CellReport| c.final_return;
    let area = |c: &CellReport| c.area;

    let (evidence, verdict) = above_all(
        r,
        &[
            ("ppo-architectures", "ncap", "mlp-256"),
            ("ppo-architectures", "ncap", "mlp-64"),
            ("ppo-architectures", "ncap", "mlp-2"),
            ("ddpg-architectures", "ncap", "mlp-256"),
        ],
        "initial",
        initial,
    );
    out.push(Checked {
        id: "C1",
        claim: "NCAP (4 parameters) starts with a high return at its initial weights",
        evidence,
        verdict,
    });

    // C2: comparable asymptotes.
    let mut evidence = Vec::new();
    let (mut any, mut all) = (false, true);
    for exp in [
        "ppo-architectures",
        "ddpg-architectures",
        "es-architectures",
    ] {
        if let (Some(a), Some(b)) = (cell(r, exp, "ncap"), cell(r, exp, "mlp-256")) {
            any = true;
            let ok = comparable(&a.final_return, &b.final_return);
            all &= ok;
            evidence.push(format!(
                "{exp}: final NCAP {} vs MLP(256, 256) {} ({})",
                a.final_return.show(),
                b.final_return.show(),
                n_of(a, b)
            ));
        }
    }
    out.push(Checked {
        id: "C2",
        claim: "NCAP reaches an asymptote comparable to MLP(256, 256) (~73k parameters)",
        evidence: evidence.join("; "),
        verdict: match (any, all) {
            (false, _) => Verdict::NotMeasured,
            (true, true) => Verdict::Holds,
            (true, false) => Verdict::DoesNotHold,
        },
    });

    // C3: ES needs roughly 10x the data of RL. NCAP starts near its
    // asymptote, so data efficiency is measured on the improvement: the
    // steps each trainer's mean curve needs to cover half the way from the
    // untrained return (PPO's first test) to the lower of the two final
    // test returns.
    let es = cell(r, "es-architectures", "ncap").or_else(|| cell(r, "es-ablations", "ncap"));
    let ppo = cell(r, "ppo-architectures", "ncap");
    let (evidence, verdict) = es
        .zip(ppo)
        .and_then(|(es, ppo)| data_ratio(es, ppo))
        .unwrap_or((String::new(), Verdict::NotMeasured));
    out.push(Checked {
        id: "C3",
        claim: "ES needs roughly 10× the data of the RL methods",
        evidence,
        verdict,
    });

    let (evidence, verdict) = above_all(
        r,
        &[
            ("ppo-architectures", "ncap", "mlp-2"),
            ("ddpg-architectures", "ncap", "mlp-2"),
        ],
        "final",
        fin,
    );
    out.push(Checked {
        id: "C4",
        claim: "Small MLPs, e.g. MLP(2, 2), perform much worse, especially under DDPG",
        evidence,
        verdict,
    });

    let (evidence, verdict) = above_all(
        r,
        &[("es-ablations", "ncap", "unconstrained")],
        "final",
        fin,
    );
    out.push(Checked {
        id: "C5",
        claim: "Sign constraints are crucial for learning",
        evidence,
        verdict,
    });

    let (evidence, verdict) = above_all(
        r,
        &[("es-ablations", "ncap", "uniform-init")],
        "initial",
        initial,
    );
    out.push(Checked {
        id: "C6",
        claim: "The constant initialisation gives the good initial performance",
        evidence,
        verdict,
    });

    let (evidence, verdict) = above_all(r, &[("es-ablations", "ncap", "unshared")], "area", area);
    out.push(Checked {
        id: "C7",
        claim: "Weight sharing gives a small data-efficiency gain",
        evidence,
        verdict,
    });

    // C8: "we remove this sparsity and find that the MLP can learn the
    // task with similar asymptotic performance as NCAP" (the paper, on the
    // dense circuit without sign constraints): its final return must be
    // comparable to NCAP's, and above the sparse circuit's without sign
    // constraints (which C5 finds does not learn).
    let (evidence, verdict) = match (
        cell(r, "sparsity", "dense-unconstrained"),
        cell(r, "sparsity", "ncap-constrained"),
        cell(r, "sparsity", "ncap-unconstrained"),
    ) {
        (Some(dense), Some(ncap), Some(sparse)) => {
            let (d, n, s) = (dense.final_return, ncap.final_return, sparse.final_return);
            (
                format!(
                    "sparsity: final {} {} vs {} {} ({}) and vs {} {} ({})",
                    dense.label,
                    d.show(),
                    ncap.label,
                    n.show(),
                    n_of(dense, ncap),
                    sparse.label,
                    s.show(),
                    n_of(dense, sparse)
                ),
                if comparable(&d, &n) && d.above(&s) {
                    Verdict::Holds
                } else {
                    Verdict::DoesNotHold
                },
            )
        }
        _ => (String::new(), Verdict::NotMeasured),
    };
    out.push(Checked {
        id: "C8",
        claim: "Removing sparsity (a dense MLP(12, 10, 10)) restores learning without sign constraints",
        evidence,
        verdict,
    });

    // C9: transfer swims at every length, better for longer bodies.
    let source = ["ppo-architectures", "es-ablations", "es-architectures"]
        .iter()
        .find_map(|e| {
            cell(r, e, "ncap")
                .filter(|c| !c.transfer.is_empty())
                .map(|c| (*e, c))
        });
    let (evidence, verdict) = match source {
        Some((exp, c)) => {
            let swims = c.transfer.iter().all(|(_, e)| e.mean > 200.0);
            let (short, long) = (&c.transfer[0], &c.transfer[c.transfer.len() - 1]);
            let longer_better = long.1.above(&short.1);
            (
                format!(
                    "{exp}: lowest mean over N' {:.1}; N' = {} {} vs N' = {} {} ({}); uniformly random actions score ≈ 98",
                    c.transfer.iter().map(|t| t.1.mean).fold(f64::INFINITY, f64::min),
                    short.0,
                    short.1.show(),
                    long.0,
                    long.1.show(),
                    n_of(c, c)
                ),
                if swims && longer_better {
                    Verdict::Holds
                } else {
                    Verdict::DoesNotHold
                },
            )
        }
        None => (String::new(), Verdict::NotMeasured),
    };
    out.push(Checked {
        id: "C9",
        claim: "Zero-shot transfer from N = 5 to N' in [3, 13] swims, better for longer bodies",
        evidence,
        verdict,
    });
    out
}

/// The claims table as Markdown.
pub fn markdown(checked: &[Checked], budget: &str, commands: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's claims, measured (budget `{budget}`)\n");
    let _ = writeln!(
        s,
        "Verdicts are computed by `ncap experiment claims` from the experiments' results \
         (means over seeds with 95 % bootstrap intervals): \"better\" needs non-overlapping \
         intervals, \"comparable\" overlapping intervals or means within 10 %; a cell with \
         fewer than {MIN_SEEDS} finished seeds is not used.\n"
    );
    let _ = writeln!(s, "| | claim (SWIMMER.md §6) | measured | verdict |");
    let _ = writeln!(s, "|---|---|---|---|");
    for c in checked {
        let ev = if c.evidence.is_empty() {
            "—"
        } else {
            &c.evidence
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            c.id,
            c.claim,
            ev,
            c.verdict.text()
        );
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

    fn est(mean: f64, lo: f64, hi: f64) -> Estimate {
        Estimate {
            n: 10,
            mean,
            lo,
            hi,
        }
    }

    #[test]
    fn comparable_means_overlap_or_ten_percent() {
        assert!(comparable(
            &est(100.0, 90.0, 110.0),
            &est(115.0, 105.0, 125.0)
        ));
        assert!(comparable(
            &est(100.0, 99.0, 101.0),
            &est(108.0, 107.0, 109.0)
        ));
        assert!(!comparable(
            &est(100.0, 99.0, 101.0),
            &est(120.0, 119.0, 121.0)
        ));
        assert!(est(10.0, 9.0, 11.0).above(&est(5.0, 4.0, 8.9)));
        assert!(!est(10.0, 9.0, 11.0).above(&est(5.0, 4.0, 9.0)));
    }

    /// A report of experiment `name` with `cells`, each with its estimate
    /// for every aggregate.
    fn report(name: &str, cells: &[(&str, Estimate)]) -> Report {
        let list: Vec<String> = cells
            .iter()
            .map(|(name, _)| {
                format!(r#"{{"name": "{name}", "label": "{name}", "algorithm": "ppo"}}"#)
            })
            .collect();
        let text = format!(
            r#"{{"name": "{name}", "title": "t", "seeds": 10, "joints": 5,
                "budgets": {{"quick": {{"note": "n", "ppo": {{"env_steps": 8192}}}}}},
                "cells": [{}]}}"#,
            list.join(", ")
        );
        let experiment = crate::experiment::Experiment::parse(&text, "test").unwrap();
        let cells = cells
            .iter()
            .map(|&(name, e)| CellReport {
                name: name.into(),
                label: name.into(),
                algorithm: crate::experiment::Algorithm::Ppo,
                seeds: Vec::new(),
                partial: Vec::new(),
                missing: Vec::new(),
                params: None,
                curve: Vec::new(),
                initial: e,
                final_return: e,
                area: e,
                transfer: Vec::new(),
            })
            .collect();
        Report {
            experiment,
            budget: "quick".into(),
            seeds: (0..10).collect(),
            cells,
        }
    }

    #[test]
    fn a_cell_with_too_few_seeds_gives_no_verdict() {
        let c4 = |ncap_seeds: usize| {
            let ncap = Estimate {
                n: ncap_seeds,
                ..est(870.0, 860.0, 880.0)
            };
            let mut r = Reports::new();
            r.insert(
                "ppo-architectures".into(),
                report(
                    "ppo-architectures",
                    &[("ncap", ncap), ("mlp-2", est(490.0, 430.0, 550.0))],
                ),
            );
            check(&r).into_iter().find(|c| c.id == "C4").unwrap()
        };
        assert_eq!(c4(10).verdict, Verdict::Holds);
        assert_eq!(c4(MIN_SEEDS).verdict, Verdict::Holds);
        let few = c4(MIN_SEEDS - 1);
        assert_eq!(few.verdict, Verdict::NotMeasured);
        assert!(few.evidence.is_empty(), "{}", few.evidence);
    }

    /// The dense circuit without sign constraints must learn as NCAP does,
    /// not merely beat the sparse circuit without them.
    #[test]
    fn sparsity_needs_the_dense_circuit_comparable_to_ncap() {
        let c8 = |dense: Estimate| {
            let mut r = Reports::new();
            r.insert(
                "sparsity".into(),
                report(
                    "sparsity",
                    &[
                        ("ncap-constrained", est(854.0, 853.0, 855.0)),
                        ("ncap-unconstrained", est(27.0, 1.0, 57.0)),
                        ("dense-unconstrained", dense),
                    ],
                ),
            );
            check(&r)
                .into_iter()
                .find(|c| c.id == "C8")
                .unwrap()
                .verdict
        };
        assert_eq!(c8(est(840.0, 800.0, 870.0)), Verdict::Holds);
        // Above the sparse circuit, far below NCAP (as measured at the quick budget).
        assert_eq!(c8(est(107.0, 91.0, 121.0)), Verdict::DoesNotHold);
        // A dense circuit that fails as the sparse one does.
        assert_eq!(c8(est(30.0, 2.0, 60.0)), Verdict::DoesNotHold);
    }

    #[test]
    fn nothing_measured_gives_not_measured() {
        let checked = check(&Reports::new());
        assert_eq!(checked.len(), 9);
        assert!(checked.iter().all(|c| c.verdict == Verdict::NotMeasured));
        assert!(markdown(&checked, "quick", &[]).contains("not yet measured"));
    }
}
