//! Proprioception: joint angles normalised to the joint limit and split into
//! dorsal and ventral bending signals (SWIMMER.md §1).

/// The joint limit of an `modules`-joint swimmer in radians: `2π / (N + 1)`
/// (360° / number of bodies, SWIMMER.md §2).
///
/// `modules = 0` is treated as 1 so the function is total; controllers never
/// hold zero modules.
pub fn joint_limit(modules: usize) -> f32 {
    let bodies = if modules == 0 { 2 } else { modules + 1 };
    core::f32::consts::TAU / bodies as f32
}

/// `clamp(angle / limit, -1, 1)`.
///
/// Non-finite angles, decided once here for every caller:
/// * `±∞` saturates to `±1` — a joint bent past its limit reads as fully bent;
/// * **NaN reads as `0`** — a failed sensor contributes no bending signal, so
///   the downstream B-neuron is driven only by its other inputs. The action
///   stays finite (see the crate docs' contract).
#[inline]
pub fn normalise(angle: f32, limit: f32) -> f32 {
    let x = angle / limit;
    if x > -1.0 {
        if x < 1.0 {
            x
        } else {
            1.0
        }
    } else if x <= -1.0 {
        -1.0
    } else {
        // NaN (either the angle, or a degenerate limit).
        0.0
    }
}

/// Split a normalised angle into `(q^d, q^v) = (max(qn, 0), max(-qn, 0))`,
/// each in `[0, 1]`: dorsal bending drives the next module's dorsal B-neuron.
#[inline]
pub fn split(qn: f32) -> (f32, f32) {
    if qn > 0.0 {
        (qn, 0.0)
    } else if qn < 0.0 {
        (0.0, -qn)
    } else {
        (0.0, 0.0)
    }
}

/// [`normalise`] then [`split`] in one pass, as the controller uses it:
/// `(q^d, q^v)` for a joint angle. NaN gives `(0, 0)`; `±∞` a fully bent side.
#[inline(always)]
pub fn proprioception(angle: f32, limit: f32) -> (f32, f32) {
    let x = angle / limit;
    let qd = if x > 0.0 {
        if x < 1.0 {
            x
        } else {
            1.0
        }
    } else {
        0.0
    };
    let qv = if x < 0.0 {
        if x > -1.0 {
            -x
        } else {
            1.0
        }
    } else {
        0.0
    };
    (qd, qv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn joint_limit_values() {
        // N = 5: 6 bodies, 60° = π/3.
        assert_eq!(joint_limit(5), core::f32::consts::TAU / 6.0);
        assert!((joint_limit(5) - PI / 3.0).abs() < 1e-7);
        assert!((joint_limit(1) - PI).abs() < 1e-7);
        assert_eq!(joint_limit(0), joint_limit(1));
    }

    #[test]
    fn normalise_vectors() {
        let limit = joint_limit(5);
        // Tolerance: one division, so within 1 ulp of the real quotient.
        let close = |a: f32, b: f32| (a - b).abs() <= f32::EPSILON;
        assert!(close(normalise(limit / 2.0, limit), 0.5));
        assert!(close(normalise(-limit / 4.0, limit), -0.25));
        assert_eq!(normalise(limit, limit), 1.0);
        assert_eq!(normalise(3.0 * limit, limit), 1.0);
        assert_eq!(normalise(-3.0 * limit, limit), -1.0);
        assert_eq!(normalise(0.0, limit), 0.0);
        assert_eq!(normalise(f32::INFINITY, limit), 1.0);
        assert_eq!(normalise(f32::NEG_INFINITY, limit), -1.0);
        assert_eq!(normalise(f32::NAN, limit), 0.0);
    }

    #[test]
    fn proprioception_is_normalise_then_split() {
        let limit = joint_limit(5);
        let mut x = -3.0f32;
        while x < 3.0 {
            let a = split(normalise(x, limit));
            let b = proprioception(x, limit);
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{x}"
            );
            x += 0.0137;
        }
        for q in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            limit,
            -limit,
        ] {
            let a = split(normalise(q, limit));
            let b = proprioception(q, limit);
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{q}"
            );
        }
    }

    #[test]
    fn split_vectors() {
        assert_eq!(split(0.5), (0.5, 0.0));
        assert_eq!(split(-0.25), (0.0, 0.25));
        assert_eq!(split(0.0), (0.0, 0.0));
        assert_eq!(split(-0.0), (0.0, 0.0));
        assert_eq!(split(1.0), (1.0, 0.0));
        assert_eq!(split(-1.0), (0.0, 1.0));
    }
}
