//! Importing the reference's Tonic checkpoints: the fixtures of
//! `scripts/tonic_fixture.py` (PyTorch, run once) give the reference
//! modules' actions (NCAP and MLP actors) on their recorded episodes, and
//! hostile checkpoints are refused with the key named.

use std::path::{Path, PathBuf};

mod common;
use common::Scratch;

use host_sim::joints::Joints;
use host_sim::policy::{Activation, AnyPolicy, TimeFeature};
use host_sim::reference::tonic::{self, ImportOptions, TonicError};
use host_sim::reference::torch_file::StateDict;
use host_sim::weights_file::{MlpSpec, NcapSpec, PolicySpec, WeightsFile};
use ncap_core::{Sharing, SignConstraint};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/tonic")
        .join(name)
}

fn import(name: &str) -> Result<WeightsFile, TonicError> {
    tonic::import(&fixture(name), ImportOptions::default())
}

fn error(name: &str, options: ImportOptions) -> String {
    match tonic::import(&fixture(name), options) {
        Ok(_) => panic!("{name} was imported"),
        Err(e) => e.to_string(),
    }
}

/// The largest difference between our actions and the reference module's
/// over the recorded episode of `checkpoint`: an NCAP is fed the joint
/// angles the module read (`angles`), an MLP the whole observation
/// (`observations`).
fn largest_difference(weights: &WeightsFile, checkpoint: &str) -> f64 {
    let text = std::fs::read_to_string(fixture("episode.json")).unwrap();
    let record: serde_json::Value = serde_json::from_str(&text).unwrap();
    let episode = &record[checkpoint];
    let mut any = weights.policy().unwrap();
    let inputs = match any {
        AnyPolicy::Mlp(_) => "observations",
        _ => "angles",
    };
    let policy = any.as_policy();
    policy.reset();
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let steps = episode[inputs].as_array().unwrap();
    assert_eq!(steps.len(), 300);
    let mut worst: f64 = 0.0;
    let mut out = vec![0.0; 5];
    for (o, a) in steps.iter().zip(episode["actions"].as_array().unwrap()) {
        policy.act(&numbers(o), &mut out).unwrap();
        for (ours, theirs) in out.iter().zip(numbers(a)) {
            worst = worst.max((ours - theirs).abs());
        }
    }
    worst
}

#[test]
fn mlp_actors_of_ddpg_and_ppo_give_the_reference_modules_actions() {
    for (checkpoint, hidden, activation) in [
        ("mlp-ddpg.pt", [32, 32], Activation::Relu),
        ("mlp-ppo.pt", [16, 16], Activation::Tanh),
    ] {
        let w = import(checkpoint).unwrap();
        assert_eq!(w.joints, 5);
        let PolicySpec::Mlp(MlpSpec {
            inputs,
            hidden: h,
            activation: a,
            time_feature,
            normaliser,
        }) = &w.policy
        else {
            panic!("{checkpoint}: not an MLP");
        };
        // Joint angles, body velocities and the time feature, read raw.
        assert_eq!((*inputs, h.as_slice(), *a), (24, &hidden[..], activation));
        assert_eq!(
            (*time_feature, normaliser),
            (Some(TimeFeature::SWIM), &None)
        );
        // float32 matrix products summed in another order: float
        // tolerance (6e-8 and 9e-8 when the fixture was made).
        let worst = largest_difference(&w, checkpoint);
        assert!(worst < 1e-6, "{checkpoint}: actions differ by {worst}");
    }
    // The activation is not in the file: the wrong one acts differently.
    let relu_ppo = tonic::import(
        &fixture("mlp-ppo.pt"),
        ImportOptions {
            activation: Some(Activation::Relu),
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert!(largest_difference(&relu_ppo, "mlp-ppo.pt") > 1e-3);
    let e = error(
        "mlp-ddpg.pt",
        ImportOptions {
            joints: Some(Joints::new(6).unwrap()),
            ..ImportOptions::default()
        },
    );
    assert!(e.contains("5 actions") && e.contains("6 joints"), "{e}");
}

#[test]
fn a_ddpg_agents_shared_circuit_gives_the_reference_modules_actions() {
    let w = import("ncap-ddpg.pt").unwrap();
    // The joint count came from the observation normaliser's width.
    assert_eq!(w.joints, 5);
    assert_eq!(w.param_names, ["prop", "osc", "ipsi", "contra"]);
    assert_eq!(w.params, [0.8734, 1.4211, 0.9572, -1.2367]);
    assert!(matches!(
        w.policy,
        PolicySpec::Ncap(NcapSpec {
            sharing: Sharing::Shared,
            signs: SignConstraint::Constrained,
            ..
        })
    ));
    let worst = largest_difference(&w, "ncap-ddpg.pt");
    assert!(worst < 1e-6, "actions differ by {worst}");
}

#[test]
fn an_unshared_module_maps_every_name_and_clamps_like_the_reference() {
    let w = import("ncap-unshared.pt").unwrap();
    assert_eq!((w.joints, w.params.len()), (5, 30));
    // Some raw values sit on the wrong side of zero and are clamped.
    assert!(w.params.iter().zip(&w.effective).any(|(r, e)| r != e));
    let worst = largest_difference(&w, "ncap-unshared.pt");
    assert!(worst < 1e-6, "actions differ by {worst}");
    // Unconstrained, the same raw values would act differently: the
    // fixture's actions tell the two apart.
    let loose = tonic::import(
        &fixture("ncap-unshared.pt"),
        ImportOptions {
            signs: SignConstraint::Unconstrained,
            ..ImportOptions::default()
        },
    )
    .unwrap();
    let d = largest_difference(&loose, "ncap-unshared.pt");
    assert!(d > 1e-3, "{d}");
}

#[test]
fn the_imported_file_round_trips_through_the_weights_file() {
    let w = import("ncap-ddpg.pt").unwrap();
    let dir = Scratch::dir("round-trip");
    let path = dir.join("w.json");
    w.write(&path).unwrap();
    let (read, _) = WeightsFile::load(&path).unwrap();
    assert_eq!(read, w);
}

#[test]
fn the_joint_count_is_checked_against_what_the_checkpoint_says() {
    let nine = ImportOptions {
        joints: Some(Joints::new(9).unwrap()),
        ..ImportOptions::default()
    };
    let e = error("ncap-ddpg.pt", nine);
    assert!(
        e.contains("normaliser") && e.contains("5 joints") && e.contains("9"),
        "{e}"
    );
    let e = error("ncap-unshared.pt", nine);
    assert!(e.contains("unshared weights give 5 joints"), "{e}");
    // A bare shared module does not say its joint count: it must be given.
    let e = error("ncap-module.pt", ImportOptions::default());
    assert!(e.contains("--joints"), "{e}");
    let seven = tonic::import(
        &fixture("ncap-module.pt"),
        ImportOptions {
            joints: Some(Joints::new(7).unwrap()),
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        (seven.joints, &seven.params),
        (7, &import("ncap-ddpg.pt").unwrap().params)
    );
    // The agent's other tensors were read too (and ignored).
    let dict = StateDict::read(&fixture("ncap-ddpg.pt")).unwrap();
    assert_eq!(
        dict.get("critic.torso.model.0.weight").unwrap().shape,
        [16, 29]
    );
}

#[test]
fn hostile_checkpoints_are_refused_with_the_key_named() {
    let d = ImportOptions::default();
    let e = error("foreign.pt", d);
    assert!(
        e.contains("not a checkpoint of the reference's actors"),
        "{e}"
    );
    assert!(e.contains("weight, bias"), "{e}");
    let e = error("mlp-no-head.pt", d);
    assert!(
        e.contains("`actor.head.loc_layer.0.weight`: missing"),
        "{e}"
    );
    let e = error("missing.pt", d);
    assert!(
        e.contains("`actor.swimmer.params.muscle_contra`: missing"),
        "{e}"
    );
    let e = error("nan.pt", d);
    assert!(
        e.contains("`actor.swimmer.params.bneuron_osc`") && e.contains("NaN"),
        "{e}"
    );
    let e = error("shape.pt", d);
    assert!(
        e.contains("`actor.swimmer.params.bneuron_prop`: shape [2]"),
        "{e}"
    );
}

#[test]
fn files_that_are_not_state_dicts_are_errors_that_name_the_file() {
    let dir = Scratch::dir("not-state-dicts");
    let bytes = std::fs::read(fixture("ncap-ddpg.pt")).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.pt", Vec::new(), "zip"),
        ("text.pt", b"not a checkpoint".to_vec(), "zip"),
        ("legacy.pt", b"\x80\x02}q\x00.".to_vec(), "before 1.6"),
        ("truncated.pt", bytes[..bytes.len() / 2].to_vec(), "zip"),
    ];
    for (name, content, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, content).unwrap();
        let e = tonic::import(&path, ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(name) && e.contains(expected), "{name}: {e}");
    }
    // A flipped byte inside a stored entry fails its CRC; one in the
    // pickle's opcodes fails the pickle. Either way an error, never a panic.
    for at in (0..bytes.len()).step_by(97) {
        let mut b = bytes.clone();
        b[at] ^= 0x5a;
        let path = dir.join("flipped.pt");
        std::fs::write(&path, &b).unwrap();
        let _ = tonic::import(&path, ImportOptions::default());
    }
    let e = error("does-not-exist.pt", ImportOptions::default());
    assert!(e.contains("does-not-exist.pt"), "{e}");
    // A directory or a FIFO is refused at once (a FIFO would block a read).
    let e = tonic::import(&dir, ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a regular file"), "{e}");
    let fifo = dir.join("fifo.pt");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let e = tonic::import(&fifo, ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
