//! The NCAP swimmer controller: weights + oscillator + commands, stepped once
//! per control step (paper §3.3, SWIMMER.md §1).

use crate::activity::{Activity, ModuleActivity};
pub use crate::commands::Commands;
use crate::error::{CommandInput, Error};
use crate::observation::{joint_limit, proprioception};
use crate::oscillator::Oscillator;
use crate::steering::Steering;
use crate::synapse::activation as f;
use crate::weights::{Sharing, SignConstraint, Weights};

/// An NCAP controller for up to `CAP` modules (joints).
///
/// One [`Controller::step`] maps the `N` joint angles to `N` actions in
/// `[-1, 1]` and advances the oscillator by one step. See the crate docs for
/// the contract and an example.
// `repr(C)` with the activity first: on a Cortex-M the step then stores
// every unit with an immediate offset from one base register (VSTR reaches
// ±1020 bytes), instead of an extra address computation per store.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Controller<const CAP: usize> {
    activity: Activity<CAP>,
    weights: Weights<CAP>,
    oscillator: Oscillator,
    commands: Commands,
    joint_limit: f32,
}

impl<const CAP: usize> Controller<CAP> {
    /// A controller from weights (which fix the module count) and an oscillator.
    pub fn new(weights: Weights<CAP>, oscillator: Oscillator) -> Self {
        let modules = weights.modules();
        Controller {
            activity: Activity::new(modules),
            weights,
            oscillator,
            commands: Commands::default(),
            joint_limit: joint_limit(modules),
        }
    }

    /// The swim task's controller at its initial weights: 4 shared,
    /// sign-constrained magnitude-1 weights and the 60/30 square oscillator.
    pub fn swim(modules: usize) -> Result<Self, Error> {
        Ok(Self::new(Weights::swim(modules)?, Oscillator::SWIM))
    }

    /// The number of modules `N`.
    pub fn modules(&self) -> usize {
        self.weights.modules()
    }

    /// Change the module count on a live controller (transfer to a longer or
    /// shorter body). The joint-angle normalisation follows the new body's
    /// joint limit; the oscillator keeps its phase. Out-of-range counts are
    /// rejected and change nothing.
    pub fn set_modules(&mut self, modules: usize) -> Result<(), Error> {
        self.weights.set_modules(modules)?;
        self.joint_limit = joint_limit(modules);
        self.activity = Activity::new(modules);
        Ok(())
    }

    /// The weights.
    pub fn weights(&self) -> &Weights<CAP> {
        &self.weights
    }

    /// Overwrite the trainable raw parameters (for trainers), as
    /// [`Weights::write_params`]: every value finite, the count exact, or
    /// nothing changes. There is no `&mut Weights` access: changing the
    /// module count behind the controller's back would skip the joint-limit
    /// update, so that goes through [`Controller::set_modules`] only.
    pub fn write_params(&mut self, raw: &[f32]) -> Result<(), Error> {
        self.weights.write_params(raw)
    }

    /// The oscillator.
    pub fn oscillator(&self) -> &Oscillator {
        &self.oscillator
    }

    /// The joint limit used to normalise angles, `2π / (N + 1)`.
    pub fn joint_limit(&self) -> f32 {
        self.joint_limit
    }

    /// The current command signals.
    pub fn commands(&self) -> Commands {
        self.commands
    }

    /// Set the turn signals `r`, `l` ∈ `[0, 1]`. Fails if turn input is
    /// switched off, or a value is non-finite or out of range (nothing changes).
    pub fn set_turn(&mut self, right: f32, left: f32) -> Result<(), Error> {
        if !self.weights.architecture().turn {
            return Err(Error::InputDisabled {
                input: CommandInput::TurnRight,
            });
        }
        let right = check_command(CommandInput::TurnRight, right)?;
        let left = check_command(CommandInput::TurnLeft, left)?;
        self.commands.turn_right = right;
        self.commands.turn_left = left;
        Ok(())
    }

    /// Set the speed signal `s` ∈ `[0, 1]`. Fails if speed input is switched
    /// off, or the value is non-finite or out of range (nothing changes).
    pub fn set_speed(&mut self, speed: f32) -> Result<(), Error> {
        if !self.weights.architecture().speed {
            return Err(Error::InputDisabled {
                input: CommandInput::Speed,
            });
        }
        self.commands.speed = check_command(CommandInput::Speed, speed)?;
        Ok(())
    }

    /// Set the turn and speed commands from the steering law `law` and the
    /// target's position in the head frame (`to_target`, metres; see
    /// [`Steering::commands`]): any input gives commands in `[0, 1]`. Needs
    /// both inputs switched on (otherwise nothing changes). Returns the
    /// commands set.
    pub fn steer(&mut self, law: &Steering, to_target: [f32; 2]) -> Result<Commands, Error> {
        let arch = self.weights.architecture();
        if !arch.turn {
            return Err(Error::InputDisabled {
                input: CommandInput::TurnRight,
            });
        }
        if !arch.speed {
            return Err(Error::InputDisabled {
                input: CommandInput::Speed,
            });
        }
        let commands = law.commands(to_target);
        self.commands = commands;
        Ok(commands)
    }

    /// Back to the start of an episode: oscillator at step 0, activities cleared.
    /// Weights and commands are kept.
    pub fn reset(&mut self) {
        self.oscillator.reset();
        self.activity = Activity::new(self.modules());
    }

    /// Put the oscillator at step `t` of an episode, as if `t` steps had
    /// been taken since [`Controller::reset`] (e.g. to resume an episode in
    /// progress). Activities are cleared; weights and commands are kept.
    pub fn seek(&mut self, t: u64) {
        self.oscillator.seek(t);
        self.activity = Activity::new(self.modules());
    }

    /// The unit activities of the last step.
    pub fn activity(&self) -> &Activity<CAP> {
        &self.activity
    }

    /// The module count, if both slices have that length.
    fn check_lengths(&self, joint_angles: &[f32], actions: &[f32]) -> Result<usize, Error> {
        let n = self.modules();
        if joint_angles.len() != n {
            return Err(Error::ObservationLength {
                expected: n,
                found: joint_angles.len(),
            });
        }
        if actions.len() != n {
            return Err(Error::ActionLength {
                expected: n,
                found: actions.len(),
            });
        }
        Ok(n)
    }

    /// One control step: `joint_angles` (radians, joint 0 nearest the head,
    /// exactly `N` values) to `actions` (exactly `N` values in `[-1, 1]`),
    /// then advance the oscillator.
    ///
    /// Joint angles may be anything, including NaN and infinities (see
    /// [`crate::observation::normalise`]); the actions are always finite.
    /// The only errors are slice lengths that differ from `N`, and then
    /// nothing changes (the oscillator does not advance).
    pub fn step(&mut self, joint_angles: &[f32], actions: &mut [f32]) -> Result<(), Error> {
        let n = self.check_lengths(joint_angles, actions)?;
        let w = &self.weights;
        let arch = w.architecture();
        let (od, ov) = self.oscillator.output();
        let limit = self.joint_limit;
        let prop = w.eff_prop();
        let ipsi = w.eff_ipsi();
        let contra = w.eff_contra();
        let speed = w.eff_speed();
        // 1 − s is the AVB drive; only present when speed input is on.
        let stop = 1.0 - self.commands.speed;

        // The loops below are specialised (head apart; speed on or off;
        // shared weights held in registers) because this is the hot path on
        // the MCU. Every variant evaluates the same expressions in the same
        // order, so all give identical bits. Zipped iterators, no indexing:
        // no bounds checks and no panic path.
        let (Some((head_unit, body_units)), Some((head_action, body_actions))) = (
            self.activity.units.split_first_mut(),
            actions.split_first_mut(),
        ) else {
            return Ok(());
        };

        // Module 0: the oscillator (and turn signals) drive the B-neurons.
        let osc = w.eff_osc();
        let turn = w.eff_turn();
        let mut d = osc[0] * od;
        let mut v = osc[1] * ov;
        if arch.turn {
            d += turn[0] * self.commands.turn_right;
            v += turn[1] * self.commands.turn_left;
        }
        if arch.speed {
            d += speed[0][0] * stop;
            v += speed[0][1] * stop;
        }
        *head_unit = module(0.0, 0.0, d, v, ipsi[0], contra[0]);
        *head_action = head_unit.md - head_unit.mv;

        // Modules 1..N: module i senses joint i − 1 (nearer the head), so the
        // wave travels head to tail.
        let body = body_units
            .iter_mut()
            .zip(body_actions.iter_mut())
            .zip(joint_angles);
        let per_module = prop.iter().zip(ipsi).zip(contra).zip(speed).skip(1);
        if arch.speed {
            for (((unit, action), &q), (((p, i), c), sp)) in body.zip(per_module) {
                let (qd, qv) = proprioception(q, limit);
                let d = p[0] * qd + sp[0] * stop;
                let v = p[1] * qv + sp[1] * stop;
                *unit = module(qd, qv, d, v, *i, *c);
                *action = unit.md - unit.mv;
            }
        } else if arch.sharing == Sharing::Shared {
            // Every slot holds the same value: load the weights once.
            let (p, i, c) = match (prop.get(1), ipsi.get(1), contra.get(1)) {
                (Some(p), Some(i), Some(c)) => (*p, *i, *c),
                _ => ([0.0; 2], [0.0; 2], [0.0; 2]),
            };
            for ((unit, action), &q) in body {
                let (qd, qv) = proprioception(q, limit);
                *unit = module(qd, qv, p[0] * qd, p[1] * qv, i, c);
                *action = unit.md - unit.mv;
            }
        } else {
            for (((unit, action), &q), (((p, i), c), _)) in body.zip(per_module) {
                let (qd, qv) = proprioception(q, limit);
                *unit = module(qd, qv, p[0] * qd, p[1] * qv, *i, *c);
                *action = unit.md - unit.mv;
            }
        }
        self.activity.modules = n;
        self.activity.step = self.oscillator.steps();
        self.activity.od = od;
        self.activity.ov = ov;
        self.oscillator.advance();
        Ok(())
    }
}

impl<const CAP: usize> Controller<CAP> {
    /// One control step like [`Controller::step`] — the same actions to the
    /// bit, the same errors, the same oscillator advance — without recording
    /// the unit activities: afterwards [`Controller::activity`] holds no
    /// modules. For firmware whose only output is the action.
    /// (`scripts/mcu-cost.sh` measures both steps on every Cortex-M board.)
    ///
    /// Why it is cheaper: in a body module the normalised angle `x` is
    /// either dorsal or ventral, so one of `q^d`, `q^v` is `0`, its B-neuron
    /// is `f(±0) = 0`, and that neuron's products drop out of both muscles
    /// exactly (`y + ±0 = y` wherever `y` is not a zero, and `f` maps both
    /// zeros to `+0`). With sign constraints the muscle driven only through
    /// the contralateral (inhibitory) synapse is `f(≤ 0) = +0` as well, and
    /// every remaining product is `≥ +0`, so `f` needs only its upper clamp.
    /// With the speed input on, both B-neurons are driven in every module and
    /// this is [`Controller::step`].
    pub fn step_lean(&mut self, joint_angles: &[f32], actions: &mut [f32]) -> Result<(), Error> {
        let arch = self.weights.architecture();
        if arch.speed {
            return self.step(joint_angles, actions);
        }
        self.check_lengths(joint_angles, actions)?;
        let w = &self.weights;
        let (od, ov) = self.oscillator.output();
        let limit = self.joint_limit;
        let (prop, ipsi, contra) = (w.eff_prop(), w.eff_ipsi(), w.eff_contra());
        let Some((head_action, body_actions)) = actions.split_first_mut() else {
            return Ok(());
        };
        let constrained = arch.signs == SignConstraint::Constrained;
        let osc = w.eff_osc();
        *head_action = if arch.turn {
            let turn = w.eff_turn();
            let d = osc[0] * od + turn[0] * self.commands.turn_right;
            let v = osc[1] * ov + turn[1] * self.commands.turn_left;
            let head = module(0.0, 0.0, d, v, ipsi[0], contra[0]);
            head.md - head.mv
        } else {
            // Without turn inputs the head is a body module whose "angle" is
            // od − ov: the oscillator drives one side at a time (see
            // `Oscillator::output`), so od − ov is od or −ov exactly, and its
            // clamp to [−1, 1] changes nothing.
            let m = LeanModule::new(osc, ipsi[0], contra[0]);
            let x = od - ov;
            if constrained {
                m.constrained_unclamped(x)
            } else {
                m.general(x)
            }
        };

        let body = body_actions.iter_mut().zip(joint_angles);
        match (arch.sharing, constrained) {
            (Sharing::Shared, true) => {
                let m = LeanModule::shared(prop, ipsi, contra);
                if m.prop[0] >= 1.0 && m.prop[1] >= 1.0 {
                    // p ≥ 1 (typical of trained swimmers): clamping x to 1
                    // before the product changes nothing after it, since
                    // x ≥ 1 gives p·x ≥ p ≥ 1 and the B-neuron saturates
                    // either way.
                    for (action, &q) in body {
                        *action = m.constrained_unclamped(q / limit);
                    }
                } else {
                    for (action, &q) in body {
                        *action = m.constrained(q / limit);
                    }
                }
            }
            (Sharing::Shared, false) => {
                let m = LeanModule::shared(prop, ipsi, contra);
                for (action, &q) in body {
                    *action = m.general(q / limit);
                }
            }
            (Sharing::Unshared, _) => {
                let per_module = prop.iter().zip(ipsi).zip(contra).skip(1);
                for ((action, &q), ((p, i), c)) in body.zip(per_module) {
                    let m = LeanModule::new(*p, *i, *c);
                    let x = q / limit;
                    *action = if constrained {
                        m.constrained(x)
                    } else {
                        m.general(x)
                    };
                }
            }
        }
        // Nothing recorded: say so, rather than leave a stale record looking
        // current (its step and oscillator values stay those of the last
        // recorded step).
        self.activity.modules = 0;
        self.oscillator.advance();
        Ok(())
    }
}

/// A body module's weights for [`Controller::step_lean`]: `[dorsal, ventral]`
/// proprioceptive, ipsilateral and contralateral weights.
#[derive(Clone, Copy)]
struct LeanModule {
    prop: [f32; 2],
    ipsi: [f32; 2],
    contra: [f32; 2],
}

impl LeanModule {
    /// Under sign constraints `prop` and `ipsi` are `≥ +0` (a constrained
    /// effective zero is never `-0.0`, see [`Weights`]), so every product
    /// below is `≥ +0` bit for bit.
    #[inline(always)]
    fn new(prop: [f32; 2], ipsi: [f32; 2], contra: [f32; 2]) -> Self {
        LeanModule { prop, ipsi, contra }
    }

    /// The weights every body module has under sharing: module 1's (the
    /// head, module 0, has its own). Zeros if the capacity holds no body
    /// module, which leaves no body action to compute anyway.
    #[inline(always)]
    fn shared(prop: &[[f32; 2]], ipsi: &[[f32; 2]], contra: &[[f32; 2]]) -> Self {
        match (prop.get(1), ipsi.get(1), contra.get(1)) {
            (Some(p), Some(i), Some(c)) => LeanModule::new(*p, *i, *c),
            _ => LeanModule::new([0.0; 2], [0.0; 2], [0.0; 2]),
        }
    }

    /// The module's action `m^d − m^v` from its normalised angle `x`, any
    /// weight signs. `x` neither positive nor negative (a zero or NaN) leaves
    /// both B-neurons at 0 and the action `+0`, as in the full step.
    #[inline(always)]
    fn general(&self, x: f32) -> f32 {
        if x > 0.0 {
            let bd = f(self.prop[0] * upper(x));
            f(self.ipsi[0] * bd) - f(self.contra[1] * bd)
        } else if x < 0.0 {
            let bv = f(self.prop[1] * upper(-x));
            f(self.contra[0] * bv) - f(self.ipsi[1] * bv)
        } else {
            0.0
        }
    }

    /// [`LeanModule::general`] when the weights are sign-constrained
    /// (`prop, ipsi ≥ +0`, `contra ≤ 0`): the
    /// contralaterally driven muscle is `+0`, and `f` of a product `≥ +0`
    /// is its upper clamp.
    #[inline(always)]
    fn constrained(&self, x: f32) -> f32 {
        self.constrained_with(x, upper)
    }

    /// [`LeanModule::constrained`] without the input clamp `min(|x|, 1)`:
    /// equal when `x` is already in `[-1, 1]` (the head's od − ov), and when
    /// both proprioceptive weights are `≥ 1` (then `x ≥ 1` saturates the
    /// B-neuron with or without the clamp, `±∞` included).
    #[inline(always)]
    fn constrained_unclamped(&self, x: f32) -> f32 {
        self.constrained_with(x, |q| q)
    }

    #[inline(always)]
    fn constrained_with(&self, x: f32, clamp_input: impl Fn(f32) -> f32) -> f32 {
        let (positive, negative) = (x > 0.0, x < 0.0);
        if negative {
            // (+0) − m^v: a subtraction, not a negation, so m^v = +0 gives +0.
            0.0 - upper(self.ipsi[1] * upper(self.prop[1] * clamp_input(-x)))
        } else if positive {
            // m^d − (+0) = m^d.
            upper(self.ipsi[0] * upper(self.prop[0] * clamp_input(x)))
        } else {
            0.0
        }
    }
}

/// `min(z, 1)` for `z ≥ +0` (never NaN here): `f` without its lower clamp.
#[inline(always)]
fn upper(z: f32) -> f32 {
    if z >= 1.0 {
        1.0
    } else {
        z
    }
}

/// One module from its B-neuron drives: B-neurons, then muscles with
/// ipsilateral excitation and contralateral inhibition (via D-neurons).
#[inline(always)]
fn module(
    qd: f32,
    qv: f32,
    drive_d: f32,
    drive_v: f32,
    ipsi: [f32; 2],
    contra: [f32; 2],
) -> ModuleActivity {
    let bd = f(drive_d);
    let bv = f(drive_v);
    let md = f(ipsi[0] * bd + contra[0] * bv);
    let mv = f(ipsi[1] * bv + contra[1] * bd);
    ModuleActivity {
        qd,
        qv,
        bd,
        bv,
        md,
        mv,
    }
}

fn check_command(input: CommandInput, v: f32) -> Result<f32, Error> {
    // `contains` is false for NaN, so this also rejects non-finite values.
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(Error::Command { input })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::Architecture;

    // A whole step worked by hand, N = 3, initial swim weights
    // (prop = osc = ipsi = 1, contra = -1). Joint limit 2π/4 = π/2.
    // t = 0: od = 1, ov = 0.
    //   module 0: bd = f(1) = 1, bv = 0 -> md = f(1 - 0) = 1, mv = f(0 - 1) = 0 -> a = 1
    //   module 1 senses q0 = π/4: qn = 0.5, qd = 0.5 -> bd = 0.5, bv = 0
    //            md = 0.5, mv = f(-0.5) = 0 -> a = 0.5
    //   module 2 senses q1 = -π: qn = -1 (clamped), qv = 1 -> bv = 1 -> a = -1
    // Exact in f32 except qn = (π/4)/(π/2), which is 0.5 within 1 ulp.
    #[test]
    fn whole_step_by_hand() {
        let mut c = Controller::<8>::swim(3).unwrap();
        let pi = core::f32::consts::PI;
        let mut a = [0.0; 3];
        c.step(&[pi / 4.0, -pi, 123.0], &mut a).unwrap();
        assert_eq!(a[0], 1.0);
        assert!((a[1] - 0.5).abs() <= f32::EPSILON, "{}", a[1]);
        assert_eq!(a[2], -1.0);
        let act = c.activity();
        assert_eq!(act.oscillator(), (1.0, 0.0));
        assert_eq!(act.step(), 0);
        let m1 = act.module(1).unwrap();
        assert!((m1.qd - 0.5).abs() <= f32::EPSILON && m1.qv == 0.0);
        assert_eq!(
            (act.module(2).unwrap().bd, act.module(2).unwrap().bv),
            (0.0, 1.0)
        );
        assert!(act.module(3).is_none());
        assert_eq!(c.oscillator().phase(), 1);
    }

    // After 30 steps the ventral oscillator fires: head action flips to -1.
    #[test]
    fn head_follows_oscillator() {
        let mut c = Controller::<8>::swim(2).unwrap();
        let mut a = [0.0; 2];
        for t in 0..120 {
            c.step(&[0.0, 0.0], &mut a).unwrap();
            let want = if t % 60 < 30 { 1.0 } else { -1.0 };
            assert_eq!(a[0], want, "t = {t}");
            assert_eq!(a[1], 0.0);
        }
        c.reset();
        c.step(&[0.0, 0.0], &mut a).unwrap();
        assert_eq!(a[0], 1.0);
    }

    // Muscle unit by hand with non-unit weights: ipsi 0.5, contra -0.25.
    // bd = 1, bv = 0.8: md = f(0.5 - 0.2) = 0.3, mv = f(0.4 - 0.25) = 0.15.
    #[test]
    fn muscle_by_hand() {
        let mut c = Controller::<4>::swim(1).unwrap();
        c.write_params(&[1.0, 1.0, 0.5, -0.25]).unwrap();
        // A single module is the head: bd = f(osc * od) = 1, bv = 0 at t = 0.
        let mut a = [0.0];
        c.step(&[0.0], &mut a).unwrap();
        // md = f(0.5 * 1 + -0.25 * 0) = 0.5, mv = f(0 + -0.25) = 0.
        assert_eq!(a[0], 0.5);
        // Now drive both head B-neurons: turn input on.
        let mut arch = Architecture::SWIM;
        arch.turn = true;
        let w = Weights::<4>::constant(arch, 1).unwrap();
        let mut c = Controller::new(w, Oscillator::SWIM);
        // params: prop, osc, ipsi, contra, turn
        c.write_params(&[1.0, 1.0, 0.5, -0.25, 1.0]).unwrap();
        c.set_turn(0.0, 0.8).unwrap();
        c.step(&[0.0], &mut a).unwrap();
        let m = *c.activity().module(0).unwrap();
        assert_eq!((m.bd, m.bv), (1.0, 0.8));
        // Tolerance: two products and one sum, within 2 ulp of 0.3 and 0.15.
        assert!((m.md - 0.3).abs() < 1e-7, "{}", m.md);
        assert!((m.mv - 0.15).abs() < 1e-7, "{}", m.mv);
    }

    // Speed: s = 0 with w_speed = -1 silences every B-neuron, so nothing moves.
    #[test]
    fn speed_zero_stops() {
        let mut arch = Architecture::SWIM;
        arch.speed = true;
        let mut c = Controller::new(Weights::<8>::constant(arch, 4).unwrap(), Oscillator::SWIM);
        let mut a = [0.0; 4];
        c.set_speed(0.0).unwrap();
        c.step(&[0.5, -0.5, 0.5, 0.0], &mut a).unwrap();
        assert_eq!(a, [0.0; 4]);
        c.set_speed(1.0).unwrap();
        c.step(&[0.5, -0.5, 0.5, 0.0], &mut a).unwrap();
        assert_eq!(a[0], 1.0);
        assert!(a[1] > 0.0 && a[2] < 0.0);
    }

    #[test]
    fn commands_are_validated() {
        let mut c = Controller::<8>::swim(5).unwrap();
        assert_eq!(
            c.set_turn(0.5, 0.5),
            Err(Error::InputDisabled {
                input: CommandInput::TurnRight
            })
        );
        let mut arch = Architecture::SWIM;
        arch.turn = true;
        arch.speed = true;
        arch.sharing = Sharing::Unshared;
        let mut c = Controller::new(Weights::<8>::constant(arch, 5).unwrap(), Oscillator::SWIM);
        assert_eq!(
            c.set_turn(f32::NAN, 0.0),
            Err(Error::Command {
                input: CommandInput::TurnRight
            })
        );
        assert_eq!(
            c.set_turn(0.0, 1.5),
            Err(Error::Command {
                input: CommandInput::TurnLeft
            })
        );
        assert_eq!(
            c.set_speed(-0.1),
            Err(Error::Command {
                input: CommandInput::Speed
            })
        );
        assert_eq!(c.commands(), Commands::default());
    }

    #[test]
    fn wrong_lengths_change_nothing() {
        let mut c = Controller::<8>::swim(5).unwrap();
        let before = c;
        let mut a = [0.0; 5];
        assert_eq!(
            c.step(&[0.0; 4], &mut a),
            Err(Error::ObservationLength {
                expected: 5,
                found: 4
            })
        );
        assert_eq!(
            c.step(&[0.0; 5], &mut [0.0; 6]),
            Err(Error::ActionLength {
                expected: 5,
                found: 6
            })
        );
        assert_eq!(c, before);
    }

    #[test]
    fn set_modules_updates_joint_limit() {
        let mut c = Controller::<16>::swim(5).unwrap();
        c.set_modules(13).unwrap();
        assert_eq!(c.joint_limit(), joint_limit(13));
        assert_eq!(c.modules(), 13);
        assert!(c.set_modules(17).is_err());
        assert_eq!(c.modules(), 13);
    }
}
