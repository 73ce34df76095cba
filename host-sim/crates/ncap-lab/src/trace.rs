//! `ncap trace`: every step of an episode as CSV.

use std::fmt::Write as _;

use crate::recording::Recording;

/// The CSV text: `step,time,reward,forward_speed,q_i…,a_i…`, then for the
/// navigate task `target_x,target_y,to_target_x,to_target_y` (the target's
/// world position; `to_target` after the step) and for a steering NCAP
/// `turn_right,turn_left,speed` (the commands the step ran with), then for
/// NCAP `od,ov` and per module `qd_i,qv_i,bd_i,bv_i,md_i,mv_i`. Floats are
/// written in Rust's shortest round-trip form, so the file reproduces the
/// run exactly.
pub fn csv(rec: &Recording) -> String {
    let n = rec.scenario.joints();
    let ncap = rec.steps.first().is_some_and(|s| s.oscillator.is_some());
    let navigate = rec.target.is_some();
    let steered = navigate && ncap;
    let mut out = String::new();
    let mut header = vec![
        "step".to_string(),
        "time".into(),
        "reward".into(),
        "forward_speed".into(),
    ];
    header.extend((0..n).map(|i| format!("q_{i}")));
    header.extend((0..n).map(|i| format!("a_{i}")));
    if navigate {
        header.extend(["target_x", "target_y", "to_target_x", "to_target_y"].map(String::from));
    }
    if steered {
        header.extend(["turn_right", "turn_left", "speed"].map(String::from));
    }
    if ncap {
        header.push("od".into());
        header.push("ov".into());
        for i in 0..n {
            for u in ["qd", "qv", "bd", "bv", "md", "mv"] {
                header.push(format!("{u}_{i}"));
            }
        }
    }
    out.push_str(&header.join(","));
    out.push('\n');
    for s in &rec.steps {
        let _ = write!(
            out,
            "{},{},{},{}",
            s.step, s.time, s.reward, s.forward_speed
        );
        for q in &s.joint_angles {
            let _ = write!(out, ",{q}");
        }
        for a in &s.actions {
            let _ = write!(out, ",{a}");
        }
        if let (Some(t), Some(v)) = (rec.target, s.to_target) {
            let _ = write!(out, ",{},{},{},{}", t[0], t[1], v[0], v[1]);
        }
        if steered {
            let c = s.commands.unwrap_or_default();
            let _ = write!(out, ",{},{},{}", c.turn_right, c.turn_left, c.speed);
        }
        if let Some((od, ov)) = s.oscillator {
            let _ = write!(out, ",{od},{ov}");
            for m in &s.units {
                let _ = write!(
                    out,
                    ",{},{},{},{},{},{}",
                    m.qd, m.qv, m.bd, m.bv, m.md, m.mv
                );
            }
        }
        out.push('\n');
    }
    out
}
