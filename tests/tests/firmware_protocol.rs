//! The firmware's text formatting and line protocol, built for the host
//! from the firmware's own sources (they are plain `no_std` code): every
//! request of the protocol table, malformed ones refused with `ERR` and no
//! change to the controller, and the number formats against std's.

#[path = "../../firmware-example/src/protocol.rs"]
mod protocol;
#[path = "../../firmware-example/src/text.rs"]
#[allow(dead_code)]
mod text;
#[path = "../../firmware-example/src/weights.rs"]
#[allow(dead_code, missing_docs)]
mod weights;

/// As the firmware's `Controller`.
type Controller = ncap_core::Controller<{ weights::CAPACITY }>;

fn controller() -> Controller {
    ncap_core::Controller::new(weights::WEIGHTS, weights::OSCILLATOR)
}

/// One request to a firmware without a steering law: the reply text, or
/// `None` for quit.
fn ask(c: &mut Controller, line: &str) -> Option<String> {
    ask_steering(c, None, line)
}

/// One request to a firmware with the steering law `law`.
fn ask_steering(
    c: &mut Controller,
    law: Option<&ncap_core::Steering>,
    line: &str,
) -> Option<String> {
    let mut reply = text::Text::<{ protocol::REPLY }>::new();
    protocol::handle(c, law, line.as_bytes(), &mut reply)?;
    Some(String::from_utf8(reply.as_bytes().to_vec()).unwrap())
}

fn hex(v: f32) -> String {
    format!("{:08x}", v.to_bits())
}

#[test]
fn a_step_over_the_protocol_equals_a_direct_step_bit_for_bit() {
    let mut over_wire = controller();
    let mut direct = controller();
    let q = [0.3f32, -0.2, f32::NAN, f32::INFINITY, 0.0];
    let line = format!("S {}", q.map(hex).join(" "));
    for _ in 0..70 {
        let reply = ask(&mut over_wire, &line).unwrap();
        let mut a = [0.0f32; 5];
        direct.step(&q, &mut a).unwrap();
        assert_eq!(reply, format!("A {}", a.map(hex).join(" ")));
    }
}

#[test]
fn a_lean_step_over_the_protocol_equals_a_direct_step_bit_for_bit() {
    let mut over_wire = controller();
    let mut direct = controller();
    let q = [-0.3f32, 0.2, f32::NAN, f32::NEG_INFINITY, -0.0];
    let line = format!("L {}", q.map(hex).join(" "));
    for _ in 0..70 {
        let reply = ask(&mut over_wire, &line).unwrap();
        let mut a = [0.0f32; 5];
        direct.step(&q, &mut a).unwrap();
        assert_eq!(reply, format!("A {}", a.map(hex).join(" ")));
    }
    assert_eq!(over_wire.oscillator(), direct.oscillator());
}

#[test]
fn every_request_of_the_table_is_answered() {
    let mut c = controller();
    assert_eq!(
        ask(&mut c, "I").unwrap(),
        format!("NCAP {} {} 5", weights::CAPACITY, weights::JOINTS)
    );
    assert_eq!(ask(&mut c, "N 3").unwrap(), "OK");
    assert_eq!(c.modules(), 3);
    assert!(
        ask(&mut c, &format!("S {}", [0.1f32; 3].map(hex).join(" ")))
            .unwrap()
            .starts_with("A ")
    );
    assert_eq!(ask(&mut c, "R").unwrap(), "OK");
    assert_eq!(ask(&mut c, "Q"), None);
}

#[test]
fn malformed_requests_get_err_and_change_nothing() {
    let mut c = controller();
    ask(&mut c, &format!("S {}", [0.2f32; 5].map(hex).join(" "))).unwrap();
    let bad = [
        "",
        "X",
        "S",
        "S 00000000",                                      // too few angles
        "S 0 0 0 0 0 0",                                   // too many
        "S 00000000 00000000 00000000 00000000 zzzzzzzz",  // not hex
        "S 00000000 00000000 00000000 00000000 123456789", // 9 digits
        "L 00000000",                                      // lean: too few
        "L 00000000 00000000 00000000 00000000 zzzzzzzz",  // lean: not hex
        "N 0",
        "N 17",
        "N 99999999999",
        "N x",
        "N 3 4",
        "T 3f800000 00000000", // the swim weights have no turn input
        "T 3f800000",
        "V 3f000000", // nor a speed input
    ];
    for line in bad {
        let before = c;
        let reply = ask(&mut c, line).unwrap();
        assert!(reply.starts_with("ERR "), "{line:?} got {reply:?}");
        assert!(c == before, "{line:?} changed the controller");
    }
}

#[test]
fn number_formats_match_std() {
    for v in [0u32, 1, 9, 10, 4_294_967_295, 123_456_789] {
        let mut t = text::Text::<32>::new();
        t.u32(v);
        assert_eq!(t.as_bytes(), v.to_string().as_bytes());
        let mut t = text::Text::<32>::new();
        t.hex32(v);
        assert_eq!(t.as_bytes(), format!("{v:08x}").as_bytes());
        assert_eq!(text::parse_hex32(format!("{v:x}").as_bytes()), Some(v));
    }
    assert_eq!(text::parse_u32(b"123456789"), Some(123_456_789));
    assert_eq!(text::parse_u32(b"1234567890"), None, "more than 9 digits");
    assert_eq!(text::parse_hex32(b"123456789"), None, "more than 8 digits");
    assert_eq!(text::parse_hex32(b""), None);
}

/// A controller with its turn and speed inputs on, as a navigating
/// firmware has (the initial weights: the protocol is what is under test).
fn navigator() -> Controller {
    let arch = ncap_core::Architecture {
        turn: true,
        speed: true,
        ..ncap_core::Architecture::SWIM
    };
    ncap_core::Controller::new(
        ncap_core::Weights::constant(arch, 5).unwrap(),
        ncap_core::Oscillator::SWIM,
    )
}

#[test]
fn a_navigate_step_over_the_protocol_equals_steering_then_a_step_bit_for_bit() {
    let law = ncap_core::Steering::new([7.5, 0.1, 3.0]).unwrap();
    let mut over_wire = navigator();
    let mut direct = navigator();
    let q = [0.3f32, -0.2, 0.1, f32::INFINITY, 0.0];
    // The target to the right, to the left, at the nose, and lost (NaN).
    let targets = [[-0.05f32, -1.0], [0.4, 0.2], [0.0, 0.0], [f32::NAN, 1.0]];
    for k in 0..80 {
        let t = targets[k % targets.len()];
        let line = format!("G {} {} {}", hex(t[0]), hex(t[1]), q.map(hex).join(" "));
        let reply = ask_steering(&mut over_wire, Some(&law), &line).unwrap();
        let mut a = [0.0f32; 5];
        direct.steer(&law, t).unwrap();
        direct.step(&q, &mut a).unwrap();
        assert_eq!(reply, format!("A {}", a.map(hex).join(" ")), "step {k}");
        assert_eq!(over_wire.commands(), direct.commands());
    }
}

#[test]
fn navigate_steps_that_cannot_run_are_refused_and_change_nothing() {
    let law = ncap_core::Steering::FIXED;
    let q = [0.1f32; 5].map(hex).join(" ");
    let zero = hex(0.0);
    let good = format!("G {zero} {zero} {q}");
    // No steering law in the firmware.
    let mut c = navigator();
    let before = c;
    assert_eq!(
        ask_steering(&mut c, None, &good).unwrap(),
        "ERR no-steering"
    );
    assert_eq!(c, before);
    // A law, but the swim weights have no turn or speed input.
    let mut c = controller();
    let before = c;
    assert_eq!(
        ask_steering(&mut c, Some(&law), &good).unwrap(),
        "ERR no-steering"
    );
    assert_eq!(c, before);
    // Malformed lines: a bad coordinate, a missing one, too few or too
    // many angles, and a full line plus one field.
    let mut c = navigator();
    let before = c;
    let long = [0.1f32; weights::CAPACITY + 1].map(hex).join(" ");
    for line in [
        format!("G zz {zero} {q}"),
        format!("G {zero}"),
        "G".to_string(),
        format!("G {zero} {zero} {}", [0.1f32; 4].map(hex).join(" ")),
        format!("G {zero} {zero} {q} {zero}"),
        format!("G {zero} {zero} {long}"),
    ] {
        let reply = ask_steering(&mut c, Some(&law), &line).unwrap();
        assert!(reply.starts_with("ERR"), "{line}: {reply}");
        assert_eq!(c, before, "{line}");
    }
}
