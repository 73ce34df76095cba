//! The host ↔ firmware line protocol. Floats travel as the 8 hex digits of
//! their IEEE bits, so every value — NaN and infinities included — crosses
//! exactly. One request line, one reply line:
//!
//! | request | effect | reply |
//! |---------|--------|-------|
//! | `S q0 q1 …` | one controller step on N joint angles | `A a0 a1 …` |
//! | `L q0 q1 …` | the same step without the activity record (`step_lean`) | `A a0 a1 …` |
//! | `G x y q0 q1 …` | navigate: the steering law sets turn and speed from `to_target` (x, y), then one step | `A a0 a1 …` or `ERR no-steering` |
//! | `N n` | change the module count (and reset) | `OK` or `ERR module-count` |
//! | `R` | reset (oscillator to step 0) | `OK` |
//! | `T r l` | turn inputs | `OK` or `ERR turn` |
//! | `V s` | speed input | `OK` or `ERR speed` |
//! | `I` | identify | `NCAP capacity joints modules` |
//! | `Q` | quit | (exit code 0) |
//!
//! Anything else gets `ERR …` and changes nothing.
//!
//! This module is plain `no_std` code with no hardware or semihosting
//! dependency (the serving loop is `hostio::serve`), so the host can build
//! it: `fuzz/fuzz_targets/protocol.rs` fuzzes [`handle`].

use ncap_core::Steering;

use crate::text::{parse_hex32, parse_u32, Text};
use crate::Controller;

/// Reply buffer size: `A` plus 16 × 9 bytes, with room to spare.
pub const REPLY: usize = 8 + 9 * crate::weights::CAPACITY;

/// Split on spaces into at most `MAX` fields.
fn fields<const MAX: usize>(line: &[u8]) -> ([&[u8]; MAX], usize) {
    let mut out: [&[u8]; MAX] = [&[]; MAX];
    let mut n = 0;
    for f in line.split(|&b| b == b' ').filter(|f| !f.is_empty()) {
        if let Some(slot) = out.get_mut(n) {
            *slot = f;
        }
        n += 1;
    }
    (out, n)
}

fn float(field: &[u8]) -> Option<f32> {
    parse_hex32(field).map(f32::from_bits)
}

/// Handle one request; `None` means quit. `law` is the baked steering law
/// the `G` (navigate) step uses, if the firmware has one.
pub fn handle(
    c: &mut Controller,
    law: Option<&Steering>,
    line: &[u8],
    reply: &mut Text<REPLY>,
) -> Option<()> {
    // A `G` line: the command, x, y and up to CAPACITY angles; one more
    // field tells an over-long line from a full one.
    const MAX: usize = 4 + crate::weights::CAPACITY;
    let (f, n) = fields::<MAX>(line);
    let args = f.get(1..n.min(MAX)).unwrap_or(&[]);
    match f.first().copied().unwrap_or(&[]) {
        cmd @ (b"S" | b"L" | b"G") => {
            let modules = c.modules();
            let mut q = [0.0f32; crate::weights::CAPACITY];
            let mut a = [0.0f32; crate::weights::CAPACITY];
            let (target, args) = if cmd == b"G" {
                let Some(law) = law else {
                    reply.str("ERR no-steering");
                    return Some(());
                };
                match (
                    args.first().and_then(|f| float(f)),
                    args.get(1).and_then(|f| float(f)),
                ) {
                    (Some(x), Some(y)) => (Some((law, [x, y])), args.get(2..).unwrap_or(&[])),
                    _ => {
                        reply.str("ERR bad-float");
                        return Some(());
                    }
                }
            } else {
                (None, args)
            };
            if args.len() != modules || n >= MAX {
                reply.str("ERR observation-length");
                return Some(());
            }
            for (slot, field) in q.iter_mut().zip(args) {
                match float(field) {
                    Some(v) => *slot = v,
                    None => {
                        reply.str("ERR bad-float");
                        return Some(());
                    }
                }
            }
            let (Some(q), Some(a)) = (q.get(..modules), a.get_mut(..modules)) else {
                reply.str("ERR observation-length");
                return Some(());
            };
            // Steering touches the commands only once the whole line has
            // parsed, so a bad line changes nothing.
            if let Some((law, to_target)) = target {
                if c.steer(law, to_target).is_err() {
                    reply.str("ERR no-steering");
                    return Some(());
                }
            }
            let stepped = if cmd == b"L" {
                c.step_lean(q, a)
            } else {
                c.step(q, a)
            };
            match stepped {
                Ok(()) => {
                    reply.str("A");
                    for v in a.iter() {
                        reply.str(" ").hex32(v.to_bits());
                    }
                }
                Err(_) => {
                    reply.str("ERR step");
                }
            }
        }
        b"N" => match args.first().and_then(|f| parse_u32(f)) {
            Some(m) if args.len() == 1 && c.set_modules(m as usize).is_ok() => {
                c.reset();
                reply.str("OK");
            }
            _ => {
                reply.str("ERR module-count");
            }
        },
        b"R" => {
            c.reset();
            reply.str("OK");
        }
        b"T" => match (
            args.first().and_then(|f| float(f)),
            args.get(1).and_then(|f| float(f)),
        ) {
            (Some(r), Some(l)) if args.len() == 2 && c.set_turn(r, l).is_ok() => {
                reply.str("OK");
            }
            _ => {
                reply.str("ERR turn");
            }
        },
        b"V" => match args.first().and_then(|f| float(f)) {
            Some(s) if args.len() == 1 && c.set_speed(s).is_ok() => {
                reply.str("OK");
            }
            _ => {
                reply.str("ERR speed");
            }
        },
        b"I" => {
            reply
                .str("NCAP ")
                .u32(crate::weights::CAPACITY as u32)
                .str(" ")
                .u32(crate::weights::JOINTS as u32)
                .str(" ")
                .u32(c.modules() as u32);
        }
        b"Q" => return None,
        _ => {
            reply.str("ERR unknown-command");
        }
    }
    Some(())
}
