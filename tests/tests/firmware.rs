//! The firmware on real Cortex-M instruction sets (QEMU) against ncap-core
//! on the host, bit for bit: in depth on the Cortex-M4F (mps2-an386), and on
//! every board of `scripts/boards.tsv` (M0 and M3 with soft float, M7, M33
//! and M55 with FPv5); and the firmware swimming in the loop with MuJoCo.
//!
//! The firmware is built here (release, panic-never; `scripts/firmware.sh`
//! for every board) so the test always checks the current sources.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use host_sim::board::Board;
use host_sim::episode::run_episode;
use host_sim::hil::{Firmware, FirmwarePolicy, Timeouts};
use host_sim::policy::NcapPolicy;
use host_sim::swimmer::{Start, SwimTask};
use host_sim::weights_file::WeightsFile;
use ncap_core::{Architecture, Controller, Oscillator, Weights};

// The very constants the firmware links.
#[path = "../../firmware-example/src/weights.rs"]
#[allow(dead_code)]
mod baked;
#[path = "../../firmware-example/src/weights_ppo.rs"]
#[allow(dead_code)]
mod baked_ppo;
#[path = "../../firmware-example/src/weights_tonic.rs"]
#[allow(dead_code)]
mod baked_tonic;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Build the firmware for `board` once per test process (`scripts/firmware.sh
/// BOARD build --release`); the path of its server ELF.
fn firmware_on(board: &str) -> PathBuf {
    static BUILT: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    let b = Board::named(board).unwrap();
    if !built.iter().any(|n| n == board) {
        let status = Command::new(repo().join("scripts/firmware.sh"))
            .args([board, "build", "--release", "--quiet"])
            // The host test's own flags must not leak into the firmware build.
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_TARGET_DIR")
            .env_remove("CARGO_BUILD_TARGET")
            .env("CARGO", env!("CARGO"))
            .status()
            .expect("run scripts/firmware.sh");
        assert!(
            status.success(),
            "firmware build for {board} failed (needs: rustup target add {})",
            b.target
        );
        built.push(board.to_owned());
    }
    repo().join(b.release_dir()).join("server")
}

/// The M4F server ELF (built once).
fn firmware() -> &'static Path {
    static ELF: OnceLock<PathBuf> = OnceLock::new();
    ELF.get_or_init(|| firmware_on("m4f"))
}

fn host_controller() -> Controller<{ baked::CAPACITY }> {
    Controller::new(baked::WEIGHTS, baked::OSCILLATOR)
}

fn bits(v: &[f32]) -> Vec<u32> {
    // NaN payloads differ between x86 and ARM; actions are never NaN, but
    // compare NaN by class so a NaN would fail loudly rather than subtly.
    v.iter()
        .map(|x| if x.is_nan() { 0x7fc0_0000 } else { x.to_bits() })
        .collect()
}

/// Joint-angle sequences the swimmer really produced: NCAP episodes on the host.
fn recorded_sequences(joints: usize, seeds: &[u64], steps: usize) -> Vec<Vec<Vec<f32>>> {
    recorded_with("firmware-example/weights.json", joints, seeds, steps)
}

/// Joint-angle sequences of episodes driven by the weights in `weights`.
fn recorded_with(weights: &str, joints: usize, seeds: &[u64], steps: usize) -> Vec<Vec<Vec<f32>>> {
    let file = WeightsFile::read(&repo().join(weights)).unwrap();
    let policy = file.policy().unwrap();
    seeds
        .iter()
        .map(|&seed| {
            let rec = host_sim::recording::record(
                &policy,
                host_sim::swimmer::Scenario::swim(joints).unwrap(),
                Start::Seed(seed),
                steps,
            )
            .unwrap();
            rec.steps
                .iter()
                .map(|s| s.joint_angles.iter().map(|&q| q as f32).collect())
                .collect()
        })
        .collect()
}

fn edge_cases(joints: usize) -> Vec<Vec<f32>> {
    let limit = ncap_core::observation::joint_limit(joints);
    let specials = [
        0.0,
        -0.0,
        limit,
        -limit,
        f32::from_bits(limit.to_bits() + 1),
        f32::from_bits(limit.to_bits() - 1),
        2.0 * limit,
        -2.0 * limit,
        1e30,
        -1e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        1e-40,
        -1e-40,
        f32::MAX,
        f32::MIN,
    ];
    let mut out = Vec::new();
    for (k, &v) in specials.iter().enumerate() {
        out.push(vec![v; joints]);
        out.push(
            (0..joints)
                .map(|j| specials[(k + j) % specials.len()])
                .collect(),
        );
    }
    out
}

/// Send `inputs` to the firmware, through its recording step or (`lean`)
/// its lean step, and to the host's recording step; every action must agree
/// bit for bit.
fn compare_steps(
    fw: &mut Firmware,
    host: &mut Controller<{ baked::CAPACITY }>,
    inputs: &[Vec<f32>],
    lean: bool,
    what: &str,
) {
    let n = host.modules();
    let mut want = vec![0.0f32; n];
    for (t, q) in inputs.iter().enumerate() {
        let got = if lean { fw.step_lean(q) } else { fw.step(q) }.unwrap();
        host.step(q, &mut want).unwrap();
        assert_eq!(
            bits(&got),
            bits(&want),
            "{what}, {} step {t}, input {q:?}",
            if lean { "lean" } else { "recording" }
        );
    }
}

/// Both firmware steps against the host, each from a reset.
fn compare(
    fw: &mut Firmware,
    host: &mut Controller<{ baked::CAPACITY }>,
    inputs: &[Vec<f32>],
    what: &str,
) {
    for lean in [false, true] {
        fw.reset().unwrap();
        host.reset();
        compare_steps(fw, host, inputs, lean, what);
    }
}

#[test]
fn firmware_actions_equal_the_host_bit_for_bit() {
    let mut fw = Firmware::start(firmware()).unwrap();
    assert_eq!(fw.capacity(), baked::CAPACITY);
    let mut host = host_controller();
    let mut steps = 0;
    for (joints, seeds) in [(5usize, &[0u64, 1, 2][..]), (8, &[3][..]), (3, &[4][..])] {
        fw.set_modules(joints).unwrap();
        host.set_modules(joints).unwrap();
        for seq in recorded_sequences(joints, seeds, 400) {
            compare(&mut fw, &mut host, &seq, &format!("recorded, N = {joints}"));
            steps += seq.len();
        }
        let edges = edge_cases(joints);
        compare(
            &mut fw,
            &mut host,
            &edges,
            &format!("edge cases, N = {joints}"),
        );
        steps += edges.len();
    }
    assert!(steps > 2000);
    // Bad requests are refused by the firmware without changing its state.
    assert!(fw.set_modules(0).is_err());
    assert!(fw.set_modules(baked::CAPACITY + 1).is_err());
    assert_eq!(fw.request("S 00000000").unwrap(), "ERR observation-length");
    assert_eq!(fw.request("S zz zz zz").unwrap(), "ERR bad-float");
    assert_eq!(fw.request("BOGUS").unwrap(), "ERR unknown-command");
    assert!(
        fw.set_speed(0.5).is_err(),
        "the swim controller has no speed input"
    );
    assert!(fw.quit().unwrap(), "firmware exits cleanly");
}

/// The parity test on every board QEMU models: recorded sequences at
/// N = 5 and 13 and the edge cases at N = 5, 13 and the capacity, through
/// both firmware steps. Soft float (M0, M3) is IEEE arithmetic too, and the
/// FPv5 parts' VMINNM/VMAXNM/VSEL clamps (chosen by LLVM from the target
/// features) must give the same bits, so every board must agree exactly.
#[test]
fn every_board_gives_the_host_actions_bit_for_bit() {
    let recorded5 = recorded_sequences(5, &[0], 300);
    let recorded13 = recorded_sequences(13, &[3], 150);
    for board in Board::all().unwrap() {
        let elf = firmware_on(&board.name);
        let mut fw = Firmware::start_on(board, &elf, Timeouts::default()).unwrap();
        assert_eq!(fw.capacity(), baked::CAPACITY, "{}", board.name);
        let mut host = host_controller();
        for (joints, recorded) in [(5usize, &recorded5), (13, &recorded13)] {
            fw.set_modules(joints).unwrap();
            host.set_modules(joints).unwrap();
            for seq in recorded.iter() {
                let what = format!("{}: recorded, N = {joints}", board.name);
                compare(&mut fw, &mut host, seq, &what);
            }
        }
        for joints in [5, 13, baked::CAPACITY] {
            fw.set_modules(joints).unwrap();
            host.set_modules(joints).unwrap();
            let what = format!("{}: edge cases, N = {joints}", board.name);
            compare(&mut fw, &mut host, &edge_cases(joints), &what);
        }
        assert!(fw.quit().unwrap(), "{} exits cleanly", board.name);
    }
}

#[test]
fn turn_and_speed_are_refused_by_the_swim_firmware_and_gate_the_host_circuit() {
    // The baked swim controller has these inputs off; check the firmware
    // refuses them, and check the host circuit with them on against the
    // same constants (the firmware demo exercises them on the chip).
    let mut fw = Firmware::start(firmware()).unwrap();
    assert!(fw.set_turn(1.0, 0.0).is_err());
    assert!(fw.quit().unwrap());
    let arch = Architecture {
        turn: true,
        speed: true,
        ..baked::ARCHITECTURE
    };
    let e = baked::EFFECTIVE;
    let w = Weights::<{ baked::CAPACITY }>::from_effective(
        arch,
        5,
        &[e[0], e[1], e[2], e[3], 1.0, -1.0],
    )
    .unwrap();
    let mut c = Controller::new(w, Oscillator::SWIM);
    c.set_speed(0.0).unwrap();
    let mut a = [0.0f32; 5];
    c.step(&[0.3; 5], &mut a).unwrap();
    assert_eq!(a, [0.0; 5], "s = 0 stops every module");
}

#[test]
fn the_firmware_demo_passes_its_own_checks() {
    firmware();
    let elf = repo().join("firmware-example/target/thumbv7em-none-eabihf/release/ncap-firmware");
    let out = host_sim::hil::qemu_command(Board::m4f().unwrap(), &elf)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("all checks passed"), "{text}");
    assert!(text.contains("N=8 step") && text.contains("N=3 step"));
}

fn hil_episode(joints: usize, start: Start) -> (f64, f64) {
    hil_episode_with(firmware(), "firmware-example/weights.json", joints, start)
}

fn hil_episode_with(elf: &Path, weights: &str, joints: usize, start: Start) -> (f64, f64) {
    let file = WeightsFile::read(&repo().join(weights)).unwrap();
    let host_policy = match file.policy().unwrap() {
        host_sim::policy::AnyPolicy::Ncap(p) => p,
        _ => panic!("NCAP weights expected"),
    };
    let mut host_policy: NcapPolicy = host_policy;
    host_policy.controller_mut().set_modules(joints).unwrap();
    let mut task = SwimTask::new(host_sim::swimmer::Scenario::swim(joints).unwrap()).unwrap();
    let host = run_episode(&mut task, &mut host_policy, start, 1000, |_, _| {}).unwrap();
    let mut fw = FirmwarePolicy::new(Firmware::start(elf).unwrap(), joints).unwrap();
    let firm = run_episode(&mut task, &mut fw, start, 1000, |_, _| {}).unwrap();
    assert!(fw.quit().unwrap());
    (firm.episode_return, host.episode_return)
}

#[test]
fn the_firmware_swims_in_the_loop_with_exactly_the_host_return() {
    for (joints, start) in [(5, Start::Seed(0)), (5, Start::Zero), (8, Start::Seed(1))] {
        let (firmware, host) = hil_episode(joints, start);
        assert_eq!(
            firmware.to_bits(),
            host.to_bits(),
            "N = {joints}, {start:?}: {firmware} vs {host}"
        );
        assert!(firmware > 500.0, "it swims: {firmware}");
    }
}

/// An NCAP actor trained by PPO (the paper's budget) bakes with `ncap
/// bake` and runs on the firmware bit for bit, in the loop too.
#[test]
fn a_ppo_trained_controller_runs_on_the_firmware_bit_for_bit() {
    let elf = firmware().with_file_name("server_ppo");
    let weights = "results/runs/ppo-ncap-n5/weights.json";
    let file = WeightsFile::read(&repo().join(weights)).unwrap();
    assert_eq!(file.provenance.algorithm.as_deref(), Some("ppo"));
    let mut fw = Firmware::start(&elf).unwrap();
    let mut host = Controller::new(baked_ppo::WEIGHTS, baked_ppo::OSCILLATOR);
    for (joints, seed) in [(5usize, 7u64), (9, 8)] {
        fw.set_modules(joints).unwrap();
        host.set_modules(joints).unwrap();
        for seq in recorded_with(weights, joints, &[seed], 500) {
            compare(
                &mut fw,
                &mut host,
                &seq,
                &format!("PPO weights, N = {joints}"),
            );
        }
        compare(
            &mut fw,
            &mut host,
            &edge_cases(joints),
            "PPO weights, edge cases",
        );
    }
    assert!(fw.quit().unwrap());
    let (firmware, host) = hil_episode_with(&elf, weights, 5, Start::Seed(0));
    assert_eq!(firmware.to_bits(), host.to_bits(), "{firmware} vs {host}");
    assert!(
        firmware > 800.0,
        "the PPO-trained controller swims: {firmware}"
    );
}

/// `ncap bake INPUT --out OUT` today writes exactly the committed `OUT`.
fn assert_bake_current(input: &str, out: &str, capacity: usize) -> WeightsFile {
    let committed = std::fs::read_to_string(repo().join(out)).unwrap();
    let command = format!("ncap bake {input} --out {out}");
    let file = WeightsFile::read(&repo().join(input)).unwrap();
    let regenerated = host_sim::bake::bake(&file, input, &command, capacity).unwrap();
    assert!(
        regenerated == committed,
        "{out} is stale: run `{command}` from the repository root"
    );
    file
}

#[test]
fn baked_ppo_weights_are_not_stale() {
    assert_bake_current(
        "results/runs/ppo-ncap-n5/weights.json",
        "firmware-example/src/weights_ppo.rs",
        baked_ppo::CAPACITY,
    );
}

#[test]
fn baked_tonic_import_is_not_stale() {
    let file = assert_bake_current(
        "results/runs/tonic-import/weights.json",
        "firmware-example/src/weights_tonic.rs",
        baked_tonic::CAPACITY,
    );
    // And the weights file is what importing the fixture gives today.
    let imported = host_sim::reference::tonic::import(
        &repo().join("host-sim/tests/fixtures/tonic/ncap-ddpg.pt"),
        Default::default(),
    )
    .unwrap();
    assert_eq!(
        (&imported.params, &imported.effective),
        (&file.params, &file.effective)
    );
}

#[test]
fn baked_firmware_weights_are_not_stale() {
    let rs = repo().join("firmware-example/src/weights.rs");
    let committed = std::fs::read_to_string(&rs).unwrap();
    let command = committed
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("//! @generated by `"))
        .and_then(|l| l.split('`').next())
        .unwrap()
        .to_owned();
    let input = "firmware-example/weights.json";
    assert!(
        command.starts_with(&format!(
            "ncap bake {input} --out firmware-example/src/weights.rs"
        )),
        "{command}"
    );
    let file = WeightsFile::read(&repo().join(input)).unwrap();
    let regenerated = host_sim::bake::bake(&file, input, &command, baked::CAPACITY).unwrap();
    assert!(
        regenerated == committed,
        "firmware-example/src/weights.rs is stale: run `{command}` from the repository root"
    );
}

/// The navigating controller (ES-trained with its steering law on the
/// Control Suite's target-reaching task) baked into `server_nav`: with the
/// target's position sent every step (`G`), the firmware steers and swims
/// to the host's return to the bit, at the trained length and transferred.
#[test]
fn the_firmware_navigates_in_the_loop_with_exactly_the_host_return() {
    let elf = firmware().with_file_name("server_nav");
    let (_, policy) = WeightsFile::load(&repo().join(NAV_WEIGHTS)).unwrap();
    let board = Board::named("m4f").unwrap();
    for (joints, start) in [(5, Start::Seed(0)), (5, Start::Seed(3)), (8, Start::Zero)] {
        let r = host_sim::hil::compare(
            board,
            &elf,
            &policy,
            host_sim::swimmer::Scenario::checked(host_sim::swimmer::Task::Navigate, joints)
                .unwrap(),
            start,
            1000,
        )
        .unwrap();
        assert!(
            r.returns_equal && r.actions_identical && r.clean_exit,
            "N = {joints}, {start:?}: {r:?}"
        );
    }
    // The swim firmware has no steering law: a navigate step is refused.
    let mut fw = Firmware::start(firmware()).unwrap();
    let reply = fw
        .request(&format!("G 0 0 {}", ["0"; 5].join(" ")))
        .unwrap();
    assert_eq!(reply, "ERR no-steering");
    assert!(fw.quit().unwrap());
    // Through `compare`, that refusal fails the episode's first step (the
    // case `ncap hil` adds its steering-law hint to), not the start.
    let r = host_sim::hil::compare(
        board,
        firmware(),
        &policy,
        host_sim::swimmer::Scenario::checked(host_sim::swimmer::Task::Navigate, 5).unwrap(),
        Start::Seed(0),
        10,
    );
    assert!(
        matches!(r, Err(host_sim::hil::HilRunError::Episode(_))),
        "{r:?}"
    );
}

const NAV_WEIGHTS: &str = "results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json";

#[test]
fn baked_navigation_weights_and_steering_law_are_not_stale() {
    let rs = repo().join("firmware-example/src/weights_nav.rs");
    let committed = std::fs::read_to_string(&rs).unwrap();
    let command = format!("ncap bake {NAV_WEIGHTS} --out firmware-example/src/weights_nav.rs");
    let file = WeightsFile::read(&repo().join(NAV_WEIGHTS)).unwrap();
    assert_eq!(file.task, host_sim::swimmer::Task::Navigate);
    let regenerated = host_sim::bake::bake(&file, NAV_WEIGHTS, &command, 16).unwrap();
    assert!(
        regenerated == committed,
        "firmware-example/src/weights_nav.rs is stale: run `{command}` from the repository root"
    );
    // The baked law is the file's, to the bit.
    assert!(committed.contains("pub const STEERING: Steering"));
    for v in &file.params[6..] {
        assert!(committed.contains(&format!("0x{:08x}", v.to_bits())), "{v}");
    }
}
