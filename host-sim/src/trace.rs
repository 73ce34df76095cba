//! `ncap trace`: every step of an episode as CSV.

use std::fmt::Write as _;

use crate::recording::Recording;

/// The CSV text: `step,time,reward,forward_speed,q_i…,a_i…`, then for NCAP
/// `od,ov` and per module `qd_i,qv_i,bd_i,bv_i,md_i,mv_i`. Floats are written
/// in Rust's shortest round-trip form, so the file reproduces the run exactly.
pub fn csv(rec: &Recording) -> String {
    let n = rec.joints;
    let ncap = rec.steps.first().is_some_and(|s| s.oscillator.is_some());
    let mut out = String::new();
    let mut header = vec![
        "step".to_string(),
        "time".into(),
        "reward".into(),
        "forward_speed".into(),
    ];
    header.extend((0..n).map(|i| format!("q_{i}")));
    header.extend((0..n).map(|i| format!("a_{i}")));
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
