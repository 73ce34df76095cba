//! The navigate task's results at a glance (`ncap experiment
//! navigate-table`): the table the README and `docs/navigate.md` show
//! between their `<!-- navigate-table -->` markers, computed from the
//! committed runs and one evaluation, nothing typed by hand.
//!
//! For each body length of the Control Suite's navigate benchmark (N = 5,
//! `swimmer6`; N = 14, `swimmer15`) it has one row per controller: NCAP
//! with the fixed steering law at its initial weights (episode seeds 0–9:
//! mean and standard deviation over the episodes); each trained cell of the
//! length's grid (each training seed's final return is its mean over
//! episode seeds 0–9; mean and standard deviation over the training seeds,
//! ddof = 0); and the published PPO figure beside them, with its source.
//! Where the report of a grid ([`super::report`]) gives bootstrap
//! intervals, this table gives the spread the published figure is quoted
//! with, so the two can be read side by side.

use ncap_core::Named;
use std::path::Path;

use super::report;
use super::{Experiment, ExperimentError};
use crate::eval::{evaluate, mean_std, EvalConfig};
use crate::policy::{AnyPolicy, NcapPolicy};
use crate::swimmer::{Scenario, Task};

/// The line before the table in a document.
pub const START: &str = "<!-- navigate-table -->";
/// The line after it.
pub const END: &str = "<!-- /navigate-table -->";

/// A body length of the benchmark and its grid.
struct Length {
    joints: usize,
    experiment: &'static str,
    /// PPO with an MLP on the same task, as published (CleanRL's
    /// benchmark of dm_control's swimmer tasks, 1e6 steps, 10 seeds).
    published_ppo: &'static str,
}

const LENGTHS: [Length; 2] = [
    Length {
        joints: 5,
        experiment: "navigate-swimmer6",
        published_ppo: "158 ± 10",
    },
    Length {
        joints: 14,
        experiment: "navigate-swimmer15",
        published_ppo: "132 ± 1",
    },
];

/// `960000` as `960 000`.
fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// Seeds `0, 1, 2, 3` as `0–3`; anything else as a list.
fn span(seeds: &[u64]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(&first), Some(&last))
            if seeds.len() > 1 && seeds.iter().copied().eq(first..=last) =>
        {
            format!("{first}–{last}")
        }
        _ => seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// The fixed law's row: NCAP's steering law at its initial weights.
fn fixed_law(length: &Length) -> Result<String, ExperimentError> {
    let invalid = |message: String| ExperimentError::Invalid {
        experiment: length.experiment.to_string(),
        message,
    };
    let policy = NcapPolicy::navigate(length.joints)
        .map_err(|e| invalid(format!("the fixed steering law: {e}")))?;
    let config = EvalConfig {
        episodes: 10,
        ..EvalConfig::default()
    };
    let policy = AnyPolicy::Ncap(policy);
    let scenario = Scenario::checked(Task::Navigate, length.joints)
        .map_err(|e| invalid(format!("the fixed steering law: {e}")))?;
    let r = evaluate(&policy, scenario, &config)
        .map_err(|e| invalid(format!("evaluating the fixed steering law: {e}")))?;
    Ok(format!(
        "| {} | NCAP + fixed steering law, initial weights | {} | no | episodes 0–9 | {:.1} ± {:.1} |",
        length.joints,
        policy.params().len(),
        r.mean_return,
        r.std_return
    ))
}

/// The table, from the experiment files in `experiments` and their
/// results under `results_root/NAME/` at `budget`. Cells with no finished
/// seed have no row; a cell's seeds are listed, so a partial cell says so.
pub fn table(
    experiments: &Path,
    results_root: &Path,
    budget: &str,
) -> Result<String, ExperimentError> {
    let mut rows = vec![
        "| N | controller | params | trained | seeds | return (mean ± std) |".to_string(),
        "|---|---|---|---|---|---|".to_string(),
    ];
    for length in &LENGTHS {
        rows.push(fixed_law(length)?);
        let exp = Experiment::read(&experiments.join(format!("{}.json", length.experiment)))?;
        exp.check_shared(experiments, budget)?;
        let seeds = exp.seed_list(None);
        let r = report::gather(&exp, budget, &seeds, &results_root.join(&exp.name))?;
        for cell in r.cells.iter().filter(|c| !c.seeds.is_empty()) {
            let returns: Vec<f64> = cell.seeds.iter().map(|s| s.result.mean_return).collect();
            let done: Vec<u64> = cell.seeds.iter().map(|s| s.seed).collect();
            let (m, s) = mean_std(&returns);
            let steps = cell.seeds.last().map_or(0, |s| s.result.env_steps);
            rows.push(format!(
                "| {} | {}, {} | {} | {} steps | {} | {m:.1} ± {s:.1} |",
                length.joints,
                cell.label,
                cell.algorithm.name().to_uppercase(),
                cell.params.unwrap_or_default(),
                grouped(steps),
                span(&done),
            ));
        }
        rows.push(format!(
            "| {} | PPO, MLP (published: CleanRL, other code) | — | 1e6 steps | 10 seeds | {} |",
            length.joints, length.published_ppo
        ));
    }
    Ok(rows.join("\n"))
}

/// `text` cut at its markers: everything up to and including the start
/// marker's line, what lies between, the rest from the end marker on, and
/// the line ending the start marker's line uses (a document saved with
/// CRLF line endings keeps them). `None` without both markers.
fn cut(text: &str) -> Option<(&str, &str, &str, &'static str)> {
    let at = text.find(START)? + START.len();
    let eol = if text[at..].starts_with("\r\n") {
        "\r\n"
    } else if text[at..].starts_with('\n') {
        "\n"
    } else {
        return None;
    };
    let (head, rest) = text.split_at(at + eol.len());
    let end = rest.find(END)?;
    Some((head, &rest[..end], &rest[end..], eol))
}

/// What `text` shows between the markers, without the trailing line
/// ending and with `\n` line endings; `None` without both markers.
pub fn shown(text: &str) -> Option<String> {
    let (_, shown, _, _) = cut(text)?;
    Some(shown.trim_end().replace("\r\n", "\n"))
}

/// `text` with `table` between the markers, in the line endings of the
/// start marker's line; `None` without both markers.
pub fn replace(text: &str, table: &str) -> Option<String> {
    let (head, _, tail, eol) = cut(text)?;
    let table = table.replace('\n', eol);
    Some(format!("{head}{table}{eol}{tail}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_grouped_in_threes() {
        assert_eq!(grouped(960_000), "960 000");
        assert_eq!(grouped(999_424), "999 424");
        assert_eq!(grouped(1_920_000), "1 920 000");
        assert_eq!(grouped(42), "42");
    }

    #[test]
    fn consecutive_seeds_are_a_range_and_others_a_list() {
        assert_eq!(span(&[0, 1, 2, 3]), "0–3");
        assert_eq!(span(&[0, 2, 3]), "0, 2, 3");
        assert_eq!(span(&[4]), "4");
        assert_eq!(span(&[]), "");
    }

    #[test]
    fn the_table_goes_between_the_markers_and_nowhere_else() {
        let doc = "intro\n<!-- navigate-table -->\nold\n<!-- /navigate-table -->\nafter\n";
        let new = replace(doc, "| a |\n| b |").unwrap();
        assert_eq!(
            new,
            "intro\n<!-- navigate-table -->\n| a |\n| b |\n<!-- /navigate-table -->\nafter\n"
        );
        assert_eq!(shown(&new).as_deref(), Some("| a |\n| b |"));
        assert_eq!(replace("no markers", "x"), None);
        assert_eq!(shown("<!-- navigate-table -->\nunclosed"), None);
        // A marker that is not on a line of its own is not a marker.
        assert_eq!(
            replace("<!-- navigate-table --> x <!-- /navigate-table -->", "t"),
            None
        );
    }

    #[test]
    fn a_crlf_document_keeps_its_line_endings() {
        let doc =
            "intro\r\n<!-- navigate-table -->\r\nold\r\n<!-- /navigate-table -->\r\nafter\r\n";
        let new = replace(doc, "| a |\n| b |").unwrap();
        assert_eq!(
            new,
            "intro\r\n<!-- navigate-table -->\r\n| a |\r\n| b |\r\n<!-- /navigate-table -->\r\nafter\r\n"
        );
        assert_eq!(shown(&new).as_deref(), Some("| a |\n| b |"));
    }
}
