//! The `ncap` binary end to end: outputs, files, error messages, exit codes.

mod common;
use common::Scratch;

use std::process::{Command, Output};

fn ncap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(args)
        .output()
        .expect("run ncap")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn eval_json_has_the_promised_fields() {
    let o = ncap(&["eval", "--episodes", "3", "--steps", "200", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["joints"], 5);
    assert_eq!(v["returns"].as_array().unwrap().len(), 3);
    let mean = v["mean_return"].as_f64().unwrap();
    let returns: Vec<f64> = v["returns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_f64().unwrap())
        .collect();
    assert!((mean - returns.iter().sum::<f64>() / 3.0).abs() < 1e-9);
    assert!(v["std_return"].as_f64().unwrap() >= 0.0);
}

#[test]
fn zero_state_is_deterministic_and_seed_independent() {
    let a = ncap(&[
        "eval",
        "--zero-state",
        "--episodes",
        "1",
        "--steps",
        "100",
        "--json",
        "--seed",
        "1",
    ]);
    let b = ncap(&[
        "eval",
        "--zero-state",
        "--episodes",
        "1",
        "--steps",
        "100",
        "--json",
        "--seed",
        "9",
    ]);
    assert!(a.status.success());
    let ra: serde_json::Value = serde_json::from_str(&stdout(&a)).unwrap();
    let rb: serde_json::Value = serde_json::from_str(&stdout(&b)).unwrap();
    assert_eq!(ra["returns"], rb["returns"]);
}

#[test]
fn errors_name_the_argument_and_exit_non_zero() {
    let o = ncap(&["eval", "--joints", "0"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--joints 0"), "{}", stderr(&o));
    let o = ncap(&["eval", "--episodes", "0"]);
    assert!(!o.status.success() && stderr(&o).contains("--episodes"));
    let o = ncap(&["eval", "--weights", "/nonexistent.json"]);
    assert!(!o.status.success() && stderr(&o).contains("/nonexistent.json"));
    let o = ncap(&["transfer", "--joints", "5..3"]);
    assert!(!o.status.success() && stderr(&o).contains("--joints"));
    let o = ncap(&["transfer", "--joints", "three"]);
    assert!(!o.status.success() && stderr(&o).contains("three"));
    let o = ncap(&["eval", "--bogus"]);
    assert!(!o.status.success());
    // The Control Suite's benchmark names fix a body length that a task
    // alone cannot: refused, with the flags that say both.
    let o = ncap(&["eval", "--task", "swimmer15", "--joints", "5"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--joints 14"),
        "{}",
        stderr(&o)
    );
    // An unknown board names the ones there are; a board's missing ELF
    // says how to build it.
    let o = ncap(&["hil", "--board", "m85"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("m85") && stderr(&o).contains("m0, m3, m4f, m7, m33, m55"));
    // `hil` on the M7 with a firmware that is not there, for weights under
    // the repository root.
    let hil_missing = |firmware: &str, weights: &str| {
        let weights = format!("{}/../{weights}", env!("CARGO_MANIFEST_DIR"));
        ncap(&[
            "hil",
            "--board",
            "m7",
            "--firmware",
            firmware,
            "--weights",
            &weights,
        ])
    };
    let o = hil_missing("/nonexistent/server", "firmware-example/weights.json");
    assert!(!o.status.success() && stderr(&o).contains("scripts/firmware.sh BOARD build"));
    // Navigating with a missing firmware is a missing firmware, not a
    // firmware without a steering law.
    let o = hil_missing(
        "/nonexistent/server_nav",
        "results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json",
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("scripts/firmware.sh BOARD build") && !stderr(&o).contains("steering"),
        "{}",
        stderr(&o)
    );
    // An MLP is refused before any firmware is looked for: no firmware
    // runs one.
    let o = hil_missing(
        "/nonexistent/server",
        "results/runs/ppo-mlp-n5/weights.json",
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("the weights hold MLP [64, 64] tanh")
            && !stderr(&o).contains("not found"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_weights_file_is_rejected_with_the_field() {
    let dir = Scratch::dir("badweights");
    let path = dir.join("w.json");
    std::fs::write(
        &path,
        r#"{"format":"ncap-weights","version":1,"joints":5,
            "policy":{"kind":"ncap","sharing":"shared","signs":"constrained","turn":false,"speed":false,
                      "oscillator":{"waveform":"square","period":60,"width":30}},
            "params":[1.0,1.0,1.0,0.5],"effective":[1.0,1.0,1.0,0.5]}"#,
    )
    .unwrap();
    let o = ncap(&["eval", "--weights", path.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("effective[3]"), "{}", stderr(&o));
}

#[test]
fn transfer_writes_table_json_and_plot() {
    let dir = Scratch::dir("transfer");
    let plot = dir.join("t.png");
    let o = ncap(&[
        "transfer",
        "--joints",
        "3..4",
        "--episodes",
        "1",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["rows"].as_array().unwrap().len(), 2);
    assert_eq!(v["rows"][1]["joints"], 4);
    let png = std::fs::read(&plot).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn trace_writes_every_step_and_unit() {
    let dir = Scratch::dir("trace");
    let out = dir.join("t.csv");
    let o = ncap(&[
        "trace",
        "--joints",
        "4",
        "--steps",
        "50",
        "--zero-state",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    // 4 fixed + 4 angles + 4 actions + od, ov + 6 units x 4 modules.
    assert_eq!(header.len(), 4 + 4 + 4 + 2 + 24);
    assert!(header.contains(&"bd_3") && header.contains(&"mv_0") && header.contains(&"q_3"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 50);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
}

#[test]
fn render_writes_a_gif_and_an_activity_png() {
    let dir = Scratch::dir("render");
    let gif = dir.join("swim.gif");
    let o = ncap(&[
        "render",
        "--steps",
        "20",
        "--size",
        "96",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&gif).unwrap()[..3], b"GIF");
    let png = std::fs::read(dir.join("swim-activity.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn curves_plot_training_runs() {
    let dir = Scratch::dir("curves");
    let run = dir.join("run");
    let o = ncap(&[
        "train",
        "es",
        "--population",
        "4",
        "--generations",
        "2",
        "--episode-steps",
        "50",
        "--eval-episodes",
        "1",
        "--quiet",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = dir.join("c.png");
    let o = ncap(&[
        "curves",
        run.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    let o = ncap(&[
        "curves",
        dir.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && stderr(&o).contains("metrics.csv"));
    // An output without an extension is refused naming it, not the
    // temporary whose random suffix the image library took for a format.
    let noext = dir.join("noext");
    let o = ncap(&[
        "curves",
        run.to_str().unwrap(),
        "--out",
        noext.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("no file extension"),
        "{e}"
    );
    assert!(
        e.contains(noext.to_str().unwrap()) && !noext.exists(),
        "{e}"
    );
}

#[test]
fn sizes_past_their_limits_are_refused_naming_the_field_not_aborted() {
    let dir = Scratch::dir("limits");
    // A 1 KB weights file claiming an MLP of two 1e8-wide layers.
    let mut w: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../results/runs/ppo-mlp-n5/weights.json"
        ))
        .unwrap(),
    )
    .unwrap();
    w["policy"]["hidden"] = serde_json::json!([100_000_000, 100_000_000]);
    w["params"] = serde_json::json!([0.5]);
    w["effective"] = serde_json::json!([0.5]);
    w["param_names"] = serde_json::json!([]);
    let evil = dir.join("evil.json");
    std::fs::write(&evil, w.to_string()).unwrap();
    let config = dir.join("config.json");
    std::fs::write(
        &config,
        r#"{"policy":{"kind":"mlp","hidden":[100000000,100000000],"activation":"tanh"}}"#,
    )
    .unwrap();
    let out = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "eval".into(),
                "--weights".into(),
                evil.to_string_lossy().into(),
            ],
            "policy.hidden",
        ),
        (
            vec!["eval".into(), "--episodes".into(), "100000000000".into()],
            "episodes",
        ),
        (
            vec!["eval".into(), "--steps".into(), "100000000000".into()],
            "episode steps",
        ),
        (
            vec![
                "transfer".into(),
                "--episodes".into(),
                "100000000000".into(),
                "--plot".into(),
                out("t.png"),
            ],
            "episodes",
        ),
        (
            vec![
                "trace".into(),
                "--steps".into(),
                "100000000000".into(),
                "--out".into(),
                out("t.csv"),
            ],
            "recorded steps",
        ),
        (
            vec![
                "render".into(),
                "--size".into(),
                "4000000000".into(),
                "--out".into(),
                out("r.gif"),
            ],
            "--size",
        ),
        (
            vec!["eval".into(), "--threads".into(), "100000".into()],
            "--threads",
        ),
        (
            vec![
                "eval".into(),
                "--seed".into(),
                "18446744073709551615".into(),
                "--episodes".into(),
                "2".into(),
            ],
            "wrap",
        ),
        (
            vec![
                "train".into(),
                "es".into(),
                "--config".into(),
                config.to_string_lossy().into(),
                "--out".into(),
                out("a"),
            ],
            "hidden",
        ),
        (
            vec![
                "train".into(),
                "es".into(),
                "--population".into(),
                "18446744073709551614".into(),
                "--out".into(),
                out("b"),
            ],
            "population",
        ),
        (
            vec![
                "train".into(),
                "es".into(),
                "--generations".into(),
                "18446744073709551614".into(),
                "--out".into(),
                out("c"),
            ],
            "generations",
        ),
    ];
    for (args, field) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = ncap(&args);
        // Exit code 1 is a reported error; a panic is 101, an allocation
        // abort a signal.
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.starts_with("error: ") && e.contains(field),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{args:?}: {e}");
    }
}

#[test]
fn a_reader_that_goes_away_ends_ncap_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // `ncap trace --out /dev/stdout | true`: the reader is gone before
    // anything is written. Like any Unix tool, ncap ends by SIGPIPE at its
    // first write: no error message, no panic.
    let mut child = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["trace", "--steps", "20", "--out", "/dev/stdout"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.signal(),
        Some(13),
        "{:?}: {}",
        o.status,
        stderr(&o)
    );
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
}

#[test]
fn navigate_table_writes_every_file_or_none() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (experiments, results) = (root.join("experiments"), root.join("results/experiments"));
    let from = |more: &[&str]| {
        let mut args = vec![
            "experiment",
            "navigate-table",
            "--experiments",
            experiments.to_str().unwrap(),
            "--results-root",
            results.to_str().unwrap(),
        ];
        args.extend(more);
        ncap(&args)
    };
    let printed = from(&[]);
    assert!(printed.status.success(), "{}", stderr(&printed));
    let table = stdout(&printed);
    assert!(table.starts_with("| N | controller |"), "{table}");

    let dir = Scratch::dir("navigate-table");
    let marked = dir.join("marked.md");
    let unmarked = dir.join("unmarked.md");
    let doc = "# Results\n<!-- navigate-table -->\nold rows\n<!-- /navigate-table -->\nafter\n";
    std::fs::write(&marked, doc).unwrap();
    std::fs::write(&unmarked, "no table here\n").unwrap();
    let both = format!("{},{}", marked.display(), unmarked.display());
    let o = from(&["--write", &both]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("unmarked.md") && stderr(&o).contains("markers"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(&marked).unwrap(),
        doc,
        "written despite the error"
    );

    let o = from(&["--write", marked.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&marked).unwrap(),
        format!("# Results\n<!-- navigate-table -->\n{table}<!-- /navigate-table -->\nafter\n")
    );

    // A document saved with CRLF line endings has markers too, and keeps
    // its line endings; a link to a document updates the document and
    // stays a link.
    let crlf = dir.join("crlf.md");
    std::fs::write(&crlf, doc.replace('\n', "\r\n")).unwrap();
    let link = dir.join("link.md");
    std::os::unix::fs::symlink(&marked, &link).unwrap();
    std::fs::write(&marked, doc).unwrap();
    let both = format!("{},{}", crlf.display(), link.display());
    let o = from(&["--write", &both]);
    assert!(o.status.success(), "{}", stderr(&o));
    let expected =
        format!("# Results\n<!-- navigate-table -->\n{table}<!-- /navigate-table -->\nafter\n");
    assert_eq!(
        std::fs::read_to_string(&crlf).unwrap(),
        expected.replace('\n', "\r\n")
    );
    assert_eq!(std::fs::read_to_string(&marked).unwrap(), expected);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
}

/// Standard output that cannot be written (`> /dev/full`) is a clean error,
/// never a panic (exit 101), for every command that prints.
#[test]
fn an_unwritable_stdout_is_an_error_not_a_panic() {
    for args in [
        &["eval", "--episodes", "1", "--steps", "10"][..],
        &["mjcf", "--joints", "3"][..],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_ncap"))
            .args(args)
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("standard output") && !err.contains("panicked"),
            "{err}"
        );
    }
}

/// An interrupted `render` (SIGINT, SIGTERM) still ends by the signal, and
/// leaves neither its output nor the temporary it was writing.
#[test]
fn an_interrupted_render_leaves_no_temporary() {
    use std::os::unix::process::ExitStatusExt;
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let dir = Scratch::dir(&format!("render-interrupted-{signal}"));
        let out = dir.join("x.gif");
        let mut command = Command::new(env!("CARGO_BIN_EXE_ncap"));
        command
            .args(["render", "--steps", "20000", "--out", out.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        // The child starts with the signal's default action: a test run
        // whose parent ignores it (a background job of a shell without job
        // control ignores SIGINT) would pass that on, and `ncap` keeps an
        // ignored signal ignored, as it should; this test is about one that
        // is not.
        // SAFETY: runs in the forked child before `exec`, and only calls
        // `signal`, which is async-signal-safe.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut command, move || {
                libc::signal(signal, libc::SIG_DFL);
                Ok(())
            });
        }
        let mut child = command.spawn().unwrap();
        let temporaries = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(".x.gif"))
                .count()
        };
        // Wait until the GIF is being written (the episode is simulated
        // first), then interrupt.
        let t = std::time::Instant::now();
        while temporaries() == 0 {
            assert!(t.elapsed().as_secs() < 120, "render never started its GIF");
            assert!(child.try_wait().unwrap().is_none(), "render ended early");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        // SAFETY: signals our own child, which has not been waited on.
        assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
        let status = child.wait().unwrap();
        assert_eq!(status.signal(), Some(signal), "{status:?}");
        assert_eq!(temporaries(), 0, "signal {signal}: a temporary is left");
        assert!(!out.exists());
    }
}

/// A trainer that trains in one process refuses `--mpi` before anything
/// starts, naming the trainers that do spread over ranks.
#[test]
fn mpi_is_refused_by_the_trainers_that_train_in_one_process() {
    for trainer in ["ppo", "ddpg"] {
        let o = ncap(&["train", trainer, "--mpi", "--out", "/nonexistent/run"]);
        assert!(!o.status.success());
        assert!(
            stderr(&o).contains("this trainer trains in one process")
                && stderr(&o).contains("`train es`"),
            "{}",
            stderr(&o)
        );
    }
}
