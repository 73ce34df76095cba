//! The weights file: round trips, and rejection of bad files naming the field.

mod common;
use common::Scratch;

use host_sim::policy::{AnyPolicy, NcapPolicy, Parametric};
use host_sim::swimmer::Task;
use host_sim::weights_file::{Provenance, WeightsFile, WeightsFileError};

fn sample() -> WeightsFile {
    let mut p = NcapPolicy::swim(5).unwrap();
    p.set_params(&[0.8, 1.3, -0.2, -0.7]).unwrap();
    WeightsFile::from_policy(&AnyPolicy::Ncap(p), Task::Swim, Provenance::default())
}

/// A navigating NCAP: the circuit with turn and speed inputs, then its
/// steering law's three parameters.
fn navigator() -> WeightsFile {
    let mut p = NcapPolicy::navigate(5).unwrap();
    p.set_params(&[0.8, 1.3, 0.9, -0.7, 1.1, -0.4, 8.0, 0.05, 12.0])
        .unwrap();
    WeightsFile::from_policy(&AnyPolicy::Ncap(p), Task::Navigate, Provenance::default())
}

fn message(text: &str) -> String {
    match WeightsFile::parse(text, "w.json") {
        Ok(_) => panic!("accepted a bad file: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn round_trip_keeps_raw_and_effective() {
    let f = sample();
    assert_eq!(f.params, vec![0.8, 1.3, -0.2, -0.7]);
    assert_eq!(f.effective, vec![0.8, 1.3, 0.0, -0.7]);
    assert_eq!(f.param_names, vec!["prop", "osc", "ipsi", "contra"]);
    let dir = Scratch::dir("round-trip");
    let path = dir.join("weights.json");
    f.write(&path).unwrap();
    let back = WeightsFile::read(&path).unwrap();
    assert_eq!(back, f);
    match back.policy().unwrap() {
        AnyPolicy::Ncap(p) => assert_eq!(p.params(), f.params),
        _ => panic!("NCAP expected"),
    }
}

/// Every policy kind round-trips through the file and acts identically.
#[test]
fn every_policy_kind_round_trips() {
    use host_sim::policy::{Activation, DensePolicy, MlpPolicy, Normaliser, TimeFeature};
    let mlp = MlpPolicy::new(24, &[6], 5, Activation::Tanh, 4)
        .unwrap()
        .with_time_feature(Some(TimeFeature::SWIM))
        .with_normaliser(Some(Normaliser {
            mean: (0..24).map(|i| i as f32 * 0.1).collect(),
            std: (0..24).map(|i| 0.5 + i as f32 * 0.01).collect(),
        }))
        .unwrap();
    let dense = DensePolicy::new(5, ncap_core::SignConstraint::Constrained, 2).unwrap();
    for policy in [AnyPolicy::Mlp(mlp), AnyPolicy::Dense(dense)] {
        let f = WeightsFile::from_policy(&policy, Task::Swim, Provenance::default());
        let text = serde_json::to_string(&f).unwrap();
        let back = WeightsFile::parse(&text, "mem").unwrap();
        assert_eq!(back, f);
        let (mut a, mut b) = (policy.clone(), back.policy().unwrap());
        let obs: Vec<f64> = (0..a
            .as_policy()
            .observation_kind()
            .len(host_sim::swimmer::Scenario::swim(5).unwrap()))
            .map(|i| (i as f64 * 0.37).sin())
            .collect();
        let (mut x, mut y) = ([0.0; 5], [0.0; 5]);
        a.as_policy().act(&obs, &mut x).unwrap();
        b.as_policy().act(&obs, &mut y).unwrap();
        assert_eq!(x, y, "{}", policy.label());
    }
}

#[test]
fn bad_files_are_rejected_naming_the_field() {
    let good = serde_json::to_string(&sample()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();

    // Truncated.
    assert!(message(&good[..good.len() / 2]).contains("malformed"));
    // Non-finite (JSON has no NaN: it arrives as null, or overflows f32).
    let mut nan = v.clone();
    nan["params"][2] = serde_json::Value::Null;
    let m = message(&nan.to_string());
    assert!(m.contains("params[2]"), "{m}");
    let mut huge = v.clone();
    huge["params"][1] = serde_json::json!(1e300);
    let m = message(&huge.to_string());
    assert!(m.contains("params[1]"), "{m}");
    // Wrongly signed effective weight.
    let mut sign = v.clone();
    sign["effective"][3] = serde_json::json!(0.5);
    let m = message(&sign.to_string());
    assert!(m.contains("effective[3]") && m.contains("sign"), "{m}");
    // Effective that is not the constrained raw value.
    let mut drift = v.clone();
    drift["effective"][0] = serde_json::json!(0.81);
    assert!(message(&drift.to_string()).contains("effective[0]"));
    // Wrong parameter count for the architecture.
    let mut count = v.clone();
    count["params"] = serde_json::json!([1.0, 1.0, 1.0]);
    count["effective"] = serde_json::json!([1.0, 1.0, 1.0]);
    assert!(message(&count.to_string()).contains("`params`"));
    // Unknown field, bad joints, wrong format, bad oscillator.
    let mut extra = v.clone();
    extra["surprise"] = serde_json::json!(1);
    assert!(message(&extra.to_string()).contains("surprise"));
    let mut joints = v.clone();
    joints["joints"] = serde_json::json!(0);
    assert!(message(&joints.to_string()).contains("`joints`"));
    let mut format = v.clone();
    format["format"] = serde_json::json!("something-else");
    assert!(message(&format.to_string()).contains("`format`"));
    v["policy"]["oscillator"]["width"] = serde_json::json!(0);
    assert!(message(&v.to_string()).contains("policy.oscillator"));
}

#[test]
fn missing_file_is_an_io_error() {
    let e = WeightsFile::read(std::path::Path::new("/nonexistent/weights.json")).unwrap_err();
    assert!(matches!(e, WeightsFileError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/weights.json"));
}

#[test]
fn a_navigator_round_trips_with_its_task_and_steering_law() {
    let f = navigator();
    assert_eq!(f.task, Task::Navigate);
    assert_eq!(f.params.len(), 9);
    assert_eq!(
        &f.param_names[4..],
        [
            "turn",
            "speed",
            "steer.turn_gain",
            "steer.speed_bias",
            "steer.speed_gain"
        ]
    );
    let text = serde_json::to_string(&f).unwrap();
    assert!(text.contains(r#""task":"navigate""#), "{text}");
    assert!(text.contains(r#""steering":true"#), "{text}");
    let back = WeightsFile::parse(&text, "mem").unwrap();
    assert_eq!(back, f);
    match back.policy().unwrap() {
        AnyPolicy::Ncap(p) => {
            assert_eq!(p.steering().unwrap().params(), [8.0, 0.05, 12.0]);
            assert_eq!(p.params(), f.params);
        }
        _ => panic!("NCAP expected"),
    }
    // A swim file says nothing of steering, and files from before the
    // task field read as the swim task.
    let swim = serde_json::to_string(&sample()).unwrap();
    assert!(!swim.contains("steering"), "{swim}");
    let mut old: serde_json::Value = serde_json::from_str(&swim).unwrap();
    old.as_object_mut().unwrap().remove("task");
    old["version"] = serde_json::json!(2);
    assert_eq!(
        WeightsFile::parse(&old.to_string(), "old").unwrap().task,
        Task::Swim
    );
}

#[test]
fn navigators_that_do_not_fit_their_task_are_rejected_naming_the_field() {
    let v: serde_json::Value = serde_json::to_value(navigator()).unwrap();
    let bad = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut w = v.clone();
        edit(&mut w);
        message(&w.to_string())
    };
    // The steering law on the swim task, and a navigator without one.
    let m = bad(&|w| w["task"] = serde_json::json!("swim"));
    assert!(
        m.contains("policy.steering") && m.contains("navigate"),
        "{m}"
    );
    let m = bad(&|w| w["policy"]["steering"] = serde_json::json!(false));
    assert!(m.contains("policy.steering"), "{m}");
    // The law needs both command inputs.
    let m = bad(&|w| w["policy"]["speed"] = serde_json::json!(false));
    assert!(m.contains("policy.steering") && m.contains("speed"), "{m}");
    // One law parameter missing; one that is not a number f32 can hold.
    let m = bad(&|w| {
        w["params"].as_array_mut().unwrap().pop();
        w["effective"].as_array_mut().unwrap().pop();
    });
    assert!(m.contains("params") && m.contains("has 9"), "{m}");
    let m = bad(&|w| w["params"][7] = serde_json::json!(1e300));
    assert!(m.contains("params[7]"), "{m}");
    // The law's effective values are its raw ones.
    let m = bad(&|w| w["effective"][8] = serde_json::json!(3.0));
    assert!(m.contains("effective[8]"), "{m}");
    // An unknown task.
    let m = bad(&|w| w["task"] = serde_json::json!("fly"));
    assert!(m.contains("task"), "{m}");
}

#[test]
fn a_navigating_mlp_reads_to_target_and_its_inputs_say_so() {
    use host_sim::policy::{Activation, MlpPolicy};
    // joints 5, to_target 2, body velocities 18.
    let mlp = MlpPolicy::new(25, &[4], 5, Activation::Tanh, 1).unwrap();
    let f = WeightsFile::from_policy(&AnyPolicy::Mlp(mlp), Task::Navigate, Provenance::default());
    let text = serde_json::to_string(&f).unwrap();
    assert_eq!(WeightsFile::parse(&text, "mem").unwrap(), f);
    // The same network claimed for the swim task has two inputs too many.
    let mut w: serde_json::Value = serde_json::from_str(&text).unwrap();
    w["task"] = serde_json::json!("swim");
    let m = message(&w.to_string());
    assert!(m.contains("policy.inputs") && m.contains("23"), "{m}");
}

/// Every weights file the repository holds (trained runs, imports, the
/// firmware's sources) loads, and its policy described again is the same
/// text: the format a family declares is the format the files were
/// written in, field for field and in order.
#[test]
fn every_committed_weights_file_loads_and_writes_back_unchanged() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut stack = vec![root.join("results"), root.join("firmware-example")];
    let (mut seen, mut current) = (0, 0);
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "json")
                && path
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().contains("weights"))
            {
                let text = std::fs::read_to_string(&path).unwrap();
                let (file, policy) = WeightsFile::parse_loaded(&text, &path.display().to_string())
                    .unwrap_or_else(|e| panic!("{e}"));
                let mut again =
                    WeightsFile::from_policy(&policy, file.task, file.provenance.clone());
                // Files of older versions are read as they are; today's
                // writer stamps today's version.
                again.version = file.version;
                let written = serde_json::to_string_pretty(&again).unwrap();
                let original = serde_json::to_string_pretty(&file).unwrap();
                assert_eq!(written, original, "{}", path.display());
                // A file of today's version is exactly what the writer
                // writes (older ones lack fields that now have defaults).
                if file.version == host_sim::weights_file::VERSION {
                    assert_eq!(
                        serde_json::from_str::<serde_json::Value>(&written).unwrap(),
                        serde_json::from_str::<serde_json::Value>(&text).unwrap(),
                        "{}",
                        path.display()
                    );
                    current += 1;
                }
                seen += 1;
            }
        }
    }
    assert!(
        seen > 100 && current > 100,
        "only {seen} weights files found, {current} of this version"
    );
}

/// A family's spec refuses fields it does not have, like the file does.
#[test]
fn an_unknown_field_in_the_policy_object_is_refused() {
    let mut v = serde_json::to_value(sample()).unwrap();
    v["policy"]["hiden"] = serde_json::json!([64]);
    let e = WeightsFile::parse(&v.to_string(), "w.json").unwrap_err();
    assert!(e.to_string().contains("hiden"), "{e}");
    let mut v = serde_json::to_value(sample()).unwrap();
    v["policy"]["kind"] = "transformer".into();
    let e = WeightsFile::parse(&v.to_string(), "w.json").unwrap_err();
    assert!(e.to_string().contains("transformer"), "{e}");
}
