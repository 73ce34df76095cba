//! Synaptic weights: layout (shared or per module), sign constraints,
//! initialisation, and the flat parameter view used by trainers.
//!
//! # Storage
//! Every synapse has a slot per module and side, up to the capacity `CAP`,
//! holding both the **raw** parameter (what a trainer moves) and its
//! **effective** value (raw passed through the sign constraint, or unchanged
//! when unconstrained), which is what the forward pass reads. With sharing, a
//! write to the one shared parameter is broadcast to every slot, so the
//! forward pass is the same code for both layouts and equal values give
//! identical outputs.
//!
//! # Flat parameter order
//! Sides are ordered dorsal then ventral; `N` is the module count.
//!
//! | layout   | order                                                                  | count at N |
//! |----------|------------------------------------------------------------------------|------------|
//! | shared   | prop, osc, ipsi, contra, \[turn\], \[speed\]                           | 4 (+1 +1)  |
//! | unshared | prop (modules 1..N, d v), osc (d v), ipsi (0..N, d v), contra (0..N, d v), \[turn (d v)\], \[speed (0..N, d v)\] | 2(N−1) + 2 + 4N (+2 +2N) |
//!
//! The swim task at N = 5 has 4 shared or 30 unshared parameters.
//!
//! # Changing the module count
//! Shared weights do not depend on N. Unshared: removing modules drops the
//! tail modules from the flat view (their slots are kept but will be
//! overwritten if the body grows again); adding modules **duplicates the
//! current tail module** into each new one (for proprioception, module
//! N−1's weights; when N was 1 there is no proprioceptive module yet and the
//! new ones keep their initial values). This is the paper's transfer by
//! "duplicating modules": a longer body repeats the learned tail segment.

use crate::error::Error;
use crate::rng::SplitMix64;
use crate::synapse::Sign;

/// Whether one set of weights is shared by all modules and both sides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Sharing {
    /// One weight per synapse type (the paper's default).
    Shared,
    /// A weight per synapse type, module and side (ablation).
    Unshared,
}

crate::named!(Sharing, "sharing", {
    Shared => "shared",
    Unshared => "unshared",
});
#[cfg(feature = "serde")]
crate::named_serde!(Sharing);

/// Whether effective weights are sign-constrained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SignConstraint {
    /// Excitatory `max(w, 0)`, inhibitory `min(w, 0)` (the paper's default).
    Constrained,
    /// Identity: raw weights are used as they are (ablation).
    Unconstrained,
}

crate::named!(SignConstraint, "sign constraint", {
    Constrained => "constrained",
    Unconstrained => "unconstrained",
});
#[cfg(feature = "serde")]
crate::named_serde!(SignConstraint);

/// The architecture switches of the circuit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Architecture {
    /// Weight sharing across modules and sides.
    pub sharing: Sharing,
    /// Sign constraints on effective weights.
    pub signs: SignConstraint,
    /// The turn inputs `r`, `l` (SMB) onto the head B-neurons.
    pub turn: bool,
    /// The speed input `s` (AVB) whose `1 − s` inhibits every B-neuron.
    pub speed: bool,
}

impl Architecture {
    /// The swim task: shared, sign-constrained, proprioception + oscillator only.
    pub const SWIM: Architecture = Architecture {
        sharing: Sharing::Shared,
        signs: SignConstraint::Constrained,
        turn: false,
        speed: false,
    };

    /// Number of flat parameters at `modules` modules.
    pub const fn param_count(&self, modules: usize) -> usize {
        let n = modules;
        match self.sharing {
            Sharing::Shared => 4 + self.turn as usize + self.speed as usize,
            Sharing::Unshared => {
                2 * n.saturating_sub(1)
                    + 2
                    + 4 * n
                    + 2 * (self.turn as usize)
                    + 2 * n * (self.speed as usize)
            }
        }
    }
}

impl Default for Architecture {
    fn default() -> Self {
        Architecture::SWIM
    }
}

/// The synapse types of the swimmer circuit (paper §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Synapse {
    /// Proprioception: bending of module i−1 onto B-neuron of module i (excitatory).
    Prop,
    /// Oscillator onto the head B-neurons (excitatory).
    Osc,
    /// B-neuron onto the same-side muscle (excitatory).
    Ipsi,
    /// B-neuron onto the opposite muscle via D-neurons (inhibitory).
    Contra,
    /// Turn signal onto the head B-neurons (excitatory).
    Turn,
    /// `1 − s` onto every B-neuron (inhibitory).
    Speed,
}

impl Synapse {
    /// All synapse types in flat-parameter order.
    pub const ALL: [Synapse; 6] = [
        Synapse::Prop,
        Synapse::Osc,
        Synapse::Ipsi,
        Synapse::Contra,
        Synapse::Turn,
        Synapse::Speed,
    ];

    /// The sign this synapse is constrained to.
    pub const fn sign(self) -> Sign {
        match self {
            Synapse::Contra | Synapse::Speed => Sign::Inhibitory,
            _ => Sign::Excitatory,
        }
    }

    /// A short name, used in weights files and generated code.
    pub const fn name(self) -> &'static str {
        match self {
            Synapse::Prop => "prop",
            Synapse::Osc => "osc",
            Synapse::Ipsi => "ipsi",
            Synapse::Contra => "contra",
            Synapse::Turn => "turn",
            Synapse::Speed => "speed",
        }
    }
}

/// The side of the body a unit or synapse belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Side {
    /// Dorsal (index 0).
    Dorsal,
    /// Ventral (index 1).
    Ventral,
}

/// What one flat parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParamInfo {
    /// The synapse type.
    pub synapse: Synapse,
    /// The module, or `None` for a shared weight.
    pub module: Option<usize>,
    /// The side, or `None` for a shared weight.
    pub side: Option<Side>,
}

/// How initial weights are drawn (SWIMMER.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Init {
    /// Magnitude 1 (the paper's default, responsible for swimming before training).
    Constant,
    /// Magnitudes uniform in `[0, 1)` (ablation).
    Uniform,
}

crate::named!(Init, "initialisation", {
    Constant => "constant",
    Uniform => "uniform",
});
#[cfg(feature = "serde")]
crate::named_serde!(Init);

/// Magnitude-1 values with the correct sign, in [`Synapse::ALL`] order.
const DEFAULT_UNITS: [f32; 6] = [1.0, 1.0, 1.0, -1.0, 1.0, -1.0];

/// One value per slot of every synapse type; `CAP` modules, two sides.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slots<const CAP: usize> {
    osc: [f32; 2],
    turn: [f32; 2],
    /// Slot 0 is unused: the head module has the oscillator instead.
    prop: [[f32; 2]; CAP],
    ipsi: [[f32; 2]; CAP],
    contra: [[f32; 2]; CAP],
    speed: [[f32; 2]; CAP],
}

impl<const CAP: usize> Slots<CAP> {
    const fn filled(v: [f32; 6]) -> Self {
        Slots {
            prop: [[v[0]; 2]; CAP],
            osc: [v[1]; 2],
            ipsi: [[v[2]; 2]; CAP],
            contra: [[v[3]; 2]; CAP],
            turn: [v[4]; 2],
            speed: [[v[5]; 2]; CAP],
        }
    }

    const fn get(&self, synapse: Synapse, module: usize, side: usize) -> f32 {
        match synapse {
            Synapse::Prop => self.prop[module][side],
            Synapse::Osc => self.osc[side],
            Synapse::Ipsi => self.ipsi[module][side],
            Synapse::Contra => self.contra[module][side],
            Synapse::Turn => self.turn[side],
            Synapse::Speed => self.speed[module][side],
        }
    }

    const fn set(&mut self, synapse: Synapse, module: usize, side: usize, v: f32) {
        match synapse {
            Synapse::Prop => self.prop[module][side] = v,
            Synapse::Osc => self.osc[side] = v,
            Synapse::Ipsi => self.ipsi[module][side] = v,
            Synapse::Contra => self.contra[module][side] = v,
            Synapse::Turn => self.turn[side] = v,
            Synapse::Speed => self.speed[module][side] = v,
        }
    }

    const fn broadcast(&mut self, synapse: Synapse, v: f32) {
        match synapse {
            Synapse::Prop => self.prop = [[v; 2]; CAP],
            Synapse::Osc => self.osc = [v; 2],
            Synapse::Ipsi => self.ipsi = [[v; 2]; CAP],
            Synapse::Contra => self.contra = [[v; 2]; CAP],
            Synapse::Turn => self.turn = [v; 2],
            Synapse::Speed => self.speed = [[v; 2]; CAP],
        }
    }

    /// Copy module `from`'s per-module weights into module `to`.
    const fn copy_module(&mut self, from: usize, to: usize, with_prop: bool) {
        // Explicit guard (callers always pass in-range modules): it lets the
        // compiler drop the bounds checks, so no panic path exists.
        if from >= CAP || to >= CAP {
            return;
        }
        if with_prop {
            self.prop[to] = self.prop[from];
        }
        self.ipsi[to] = self.ipsi[from];
        self.contra[to] = self.contra[from];
        self.speed[to] = self.speed[from];
    }
}

/// Where a flat parameter lives.
#[derive(Debug, Clone, Copy)]
struct Location {
    synapse: Synapse,
    /// `None`: shared, broadcast to every slot.
    slot: Option<(usize, usize)>,
}

/// The circuit's weights for up to `CAP` modules.
///
/// Invariants, kept by every method: raw weights are finite; effective
/// weights are the constrained raw weights (or, for [`Weights::from_effective`],
/// the given values, checked to have the right signs); a constrained
/// effective zero is always `+0.0`; `1 <= modules <= CAP`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights<const CAP: usize> {
    arch: Architecture,
    modules: usize,
    raw: Slots<CAP>,
    effective: Slots<CAP>,
}

impl<const CAP: usize> Weights<CAP> {
    const CAPACITY_OK: () = assert!(
        CAP >= 1,
        "a controller needs capacity for at least one module: raise CAP"
    );

    /// Weights of the given architecture at `modules` modules, initialised by
    /// `init`; `seed` draws the uniform magnitudes and, when unconstrained, the
    /// random signs (it is unused for constrained constant init).
    ///
    /// Draws happen in flat-parameter order at `modules` modules, so the same
    /// seed gives the same weights whatever `CAP` is.
    pub fn new(arch: Architecture, modules: usize, init: Init, seed: u64) -> Result<Self, Error> {
        let mut w = Self::constant(arch, modules)?;
        if init == Init::Constant && arch.signs == SignConstraint::Constrained {
            return Ok(w);
        }
        let mut rng = SplitMix64::new(seed);
        for index in 0..w.param_count() {
            let Some(loc) = w.locate(index) else { break };
            let magnitude = match init {
                Init::Constant => 1.0,
                Init::Uniform => rng.next_unit_f32(),
            };
            let sign = match arch.signs {
                SignConstraint::Constrained => loc.synapse.sign().unit(),
                SignConstraint::Unconstrained => rng.next_sign(),
            };
            w.write(loc, sign * magnitude);
        }
        // Slots past `modules` repeat the tail, as if the body had grown.
        w.fill_from_tail(modules);
        Ok(w)
    }

    /// The paper's default: magnitude-1 weights with their correct signs.
    pub fn constant(arch: Architecture, modules: usize) -> Result<Self, Error> {
        let () = Self::CAPACITY_OK;
        check_modules(modules, CAP)?;
        let slots = Slots::filled(DEFAULT_UNITS);
        Ok(Weights {
            arch,
            modules,
            raw: slots,
            effective: slots,
        })
    }

    /// The swim task's initial weights at `modules` modules (shared, constrained,
    /// magnitude 1: `w_prop = w_osc = w_ipsi = 1`, `w_contra = −1`).
    pub fn swim(modules: usize) -> Result<Self, Error> {
        Self::constant(Architecture::SWIM, modules)
    }

    /// Weights from a flat vector of **effective** values in the layout's
    /// flat order (see the module docs), as written by `ncap bake`.
    ///
    /// A `const fn`, so trained weights can be baked into a `const`: a
    /// non-finite value, a wrong sign (when constrained), a wrong length or a
    /// bad module count then fails at compile time. Raw and effective values
    /// are both set to `values`; unshared slots past `modules` repeat the tail
    /// module, as [`Weights::set_modules`] would.
    pub const fn from_effective(
        arch: Architecture,
        modules: usize,
        values: &[f32],
    ) -> Result<Self, Error> {
        if let Err(e) = check_modules(modules, CAP) {
            return Err(e);
        }
        let expected = arch.param_count(modules);
        if values.len() != expected {
            return Err(Error::ParamCount {
                expected,
                found: values.len(),
            });
        }
        let mut raw = Slots::filled(DEFAULT_UNITS);
        let mut effective = raw;
        let mut index = 0;
        while index < expected {
            let v = values[index];
            if !v.is_finite() {
                return Err(Error::NonFiniteWeight { index });
            }
            let Some(loc) = locate(arch, modules, index) else {
                return Err(Error::ParamIndex {
                    index,
                    count: expected,
                });
            };
            if matches!(arch.signs, SignConstraint::Constrained) && !loc.synapse.sign().admits(v) {
                return Err(Error::WrongSign { index });
            }
            // A constrained effective zero is +0.0 whichever zero was given,
            // as `Sign::constrain` makes it (the lean step relies on it).
            let e = if matches!(arch.signs, SignConstraint::Constrained) && v == 0.0 {
                0.0
            } else {
                v
            };
            match loc.slot {
                None => {
                    raw.broadcast(loc.synapse, v);
                    effective.broadcast(loc.synapse, e);
                }
                Some((m, s)) => {
                    raw.set(loc.synapse, m, s, v);
                    effective.set(loc.synapse, m, s, e);
                }
            }
            index += 1;
        }
        let mut w = Weights {
            arch,
            modules,
            raw,
            effective,
        };
        w.fill_from_tail(modules);
        Ok(w)
    }

    /// The architecture switches.
    pub const fn architecture(&self) -> Architecture {
        self.arch
    }

    /// The current module count.
    pub const fn modules(&self) -> usize {
        self.modules
    }

    /// The capacity `CAP`.
    pub const fn capacity(&self) -> usize {
        CAP
    }

    /// Number of flat parameters at the current module count.
    pub const fn param_count(&self) -> usize {
        self.arch.param_count(self.modules)
    }

    /// What flat parameter `index` is.
    pub fn param_info(&self, index: usize) -> Result<ParamInfo, Error> {
        let loc = self.locate_param(index)?;
        Ok(ParamInfo {
            synapse: loc.synapse,
            module: loc.slot.map(|(m, _)| m),
            side: loc
                .slot
                .map(|(_, s)| if s == 0 { Side::Dorsal } else { Side::Ventral }),
        })
    }

    /// Raw parameter `index`.
    pub fn param(&self, index: usize) -> Result<f32, Error> {
        let loc = self.locate_param(index)?;
        Ok(self
            .raw
            .get(loc.synapse, loc.slot_module(), loc.slot_side()))
    }

    /// Effective (constrained) value of parameter `index`.
    pub fn effective(&self, index: usize) -> Result<f32, Error> {
        let loc = self.locate_param(index)?;
        Ok(self
            .effective
            .get(loc.synapse, loc.slot_module(), loc.slot_side()))
    }

    /// Set raw parameter `index`. Non-finite values are rejected (nothing changes).
    pub fn set_param(&mut self, index: usize, raw: f32) -> Result<(), Error> {
        let loc = self.locate_param(index)?;
        if !raw.is_finite() {
            return Err(Error::NonFiniteWeight { index });
        }
        self.write(loc, raw);
        Ok(())
    }

    /// Copy all raw parameters into `out`, which must hold exactly
    /// [`Weights::param_count`] values.
    pub fn read_params(&self, out: &mut [f32]) -> Result<(), Error> {
        self.check_len(out.len())?;
        for (index, slot) in out.iter_mut().enumerate() {
            *slot = self.param(index)?;
        }
        Ok(())
    }

    /// Copy all effective parameters into `out` (length [`Weights::param_count`]).
    pub fn read_effective(&self, out: &mut [f32]) -> Result<(), Error> {
        self.check_len(out.len())?;
        for (index, slot) in out.iter_mut().enumerate() {
            *slot = self.effective(index)?;
        }
        Ok(())
    }

    /// Replace all raw parameters. The whole vector is validated first: on
    /// error nothing has changed.
    pub fn write_params(&mut self, raw: &[f32]) -> Result<(), Error> {
        self.check_len(raw.len())?;
        if let Some(index) = raw.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteWeight { index });
        }
        for (index, &v) in raw.iter().enumerate() {
            if let Some(loc) = self.locate(index) {
                self.write(loc, v);
            }
        }
        // Keep the tail-duplication rule true for slots past N.
        self.fill_from_tail(self.modules);
        Ok(())
    }

    /// Change the module count (body transfer). See the module docs for how
    /// unshared weights are duplicated or removed. Out-of-range counts are
    /// rejected and change nothing.
    pub fn set_modules(&mut self, modules: usize) -> Result<(), Error> {
        check_modules(modules, CAP)?;
        if modules > self.modules && self.arch.sharing == Sharing::Unshared {
            self.fill_from_tail(self.modules);
        }
        self.modules = modules;
        Ok(())
    }

    fn check_len(&self, found: usize) -> Result<(), Error> {
        let expected = self.param_count();
        if found != expected {
            return Err(Error::ParamCount { expected, found });
        }
        Ok(())
    }

    /// Slots `modules..CAP` become copies of module `modules - 1` (the tail).
    const fn fill_from_tail(&mut self, modules: usize) {
        if matches!(self.arch.sharing, Sharing::Shared) || modules == 0 {
            return;
        }
        let tail = modules - 1;
        let mut m = modules;
        while m < CAP {
            // Module 0 has no proprioceptive weights to copy.
            self.raw.copy_module(tail, m, tail >= 1);
            self.effective.copy_module(tail, m, tail >= 1);
            m += 1;
        }
    }

    fn write(&mut self, loc: Location, raw: f32) {
        let eff = match self.arch.signs {
            SignConstraint::Constrained => loc.synapse.sign().constrain(raw),
            SignConstraint::Unconstrained => raw,
        };
        match loc.slot {
            None => {
                self.raw.broadcast(loc.synapse, raw);
                self.effective.broadcast(loc.synapse, eff);
            }
            Some((m, s)) => {
                self.raw.set(loc.synapse, m, s, raw);
                self.effective.set(loc.synapse, m, s, eff);
            }
        }
    }

    /// Map a flat index to its slot, following the table in the module docs.
    const fn locate(&self, index: usize) -> Option<Location> {
        locate(self.arch, self.modules, index)
    }

    /// [`Self::locate`], with the out-of-range index as an error.
    fn locate_param(&self, index: usize) -> Result<Location, Error> {
        self.locate(index).ok_or(Error::ParamIndex {
            index,
            count: self.param_count(),
        })
    }

    // The forward pass reads effective weights directly; these are crate-internal.
    #[inline(always)]
    pub(crate) fn eff_osc(&self) -> [f32; 2] {
        self.effective.osc
    }
    #[inline(always)]
    pub(crate) fn eff_turn(&self) -> [f32; 2] {
        self.effective.turn
    }
    #[inline(always)]
    pub(crate) fn eff_prop(&self) -> &[[f32; 2]; CAP] {
        &self.effective.prop
    }
    #[inline(always)]
    pub(crate) fn eff_ipsi(&self) -> &[[f32; 2]; CAP] {
        &self.effective.ipsi
    }
    #[inline(always)]
    pub(crate) fn eff_contra(&self) -> &[[f32; 2]; CAP] {
        &self.effective.contra
    }
    #[inline(always)]
    pub(crate) fn eff_speed(&self) -> &[[f32; 2]; CAP] {
        &self.effective.speed
    }

    /// Effective weight of `synapse` at `module` and `side` (0 dorsal, 1 ventral),
    /// whatever the layout. Out-of-range modules read as `None`.
    pub fn synapse_weight(&self, synapse: Synapse, module: usize, side: Side) -> Option<f32> {
        if module >= self.modules {
            return None;
        }
        let s = match side {
            Side::Dorsal => 0,
            Side::Ventral => 1,
        };
        Some(self.effective.get(synapse, module, s))
    }
}

impl Location {
    fn slot_module(&self) -> usize {
        // Shared weights are broadcast, so any slot reads the same value;
        // module 1 exists in every Slots (prop slot 0 is unused but also written).
        self.slot.map(|(m, _)| m).unwrap_or(0)
    }
    fn slot_side(&self) -> usize {
        self.slot.map(|(_, s)| s).unwrap_or(0)
    }
}

/// Map a flat index to its slot, following the table in the module docs.
/// A `const fn` so baked weights are checked at compile time.
const fn locate(a: Architecture, n: usize, index: usize) -> Option<Location> {
    const fn at(synapse: Synapse, module: usize, side: usize) -> Option<Location> {
        Some(Location {
            synapse,
            slot: Some((module, side)),
        })
    }
    match a.sharing {
        Sharing::Shared => {
            // Present synapse types in flat order: the first four always,
            // then turn and speed when switched on.
            let mut remaining = index;
            let mut k = 0;
            while k < Synapse::ALL.len() {
                let synapse = Synapse::ALL[k];
                let present = match synapse {
                    Synapse::Turn => a.turn,
                    Synapse::Speed => a.speed,
                    _ => true,
                };
                if present {
                    if remaining == 0 {
                        return Some(Location {
                            synapse,
                            slot: None,
                        });
                    }
                    remaining -= 1;
                }
                k += 1;
            }
            None
        }
        Sharing::Unshared => {
            if n == 0 {
                return None;
            }
            let mut i = index;
            let prop = 2 * (n - 1);
            if i < prop {
                return at(Synapse::Prop, 1 + i / 2, i % 2);
            }
            i -= prop;
            if i < 2 {
                return at(Synapse::Osc, 0, i);
            }
            i -= 2;
            if i < 2 * n {
                return at(Synapse::Ipsi, i / 2, i % 2);
            }
            i -= 2 * n;
            if i < 2 * n {
                return at(Synapse::Contra, i / 2, i % 2);
            }
            i -= 2 * n;
            if a.turn {
                if i < 2 {
                    return at(Synapse::Turn, 0, i);
                }
                i -= 2;
            }
            if a.speed && i < 2 * n {
                return at(Synapse::Speed, i / 2, i % 2);
            }
            None
        }
    }
}

const fn check_modules(modules: usize, capacity: usize) -> Result<(), Error> {
    if modules == 0 || modules > capacity {
        Err(Error::ModuleCount {
            requested: modules,
            capacity,
        })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swim_task_has_four_shared_parameters() {
        let w = Weights::<8>::swim(5).unwrap();
        assert_eq!(w.param_count(), 4);
        let mut raw = [0.0; 4];
        w.read_params(&mut raw).unwrap();
        assert_eq!(raw, [1.0, 1.0, 1.0, -1.0]);
        let names: [Synapse; 4] = core::array::from_fn(|i| w.param_info(i).unwrap().synapse);
        assert_eq!(
            names,
            [Synapse::Prop, Synapse::Osc, Synapse::Ipsi, Synapse::Contra]
        );
    }

    #[test]
    fn unshared_counts() {
        let mut a = Architecture::SWIM;
        a.sharing = Sharing::Unshared;
        assert_eq!(a.param_count(5), 30);
        assert_eq!(a.param_count(1), 6);
        a.turn = true;
        a.speed = true;
        assert_eq!(a.param_count(5), 30 + 2 + 10);
        let mut s = Architecture::SWIM;
        s.turn = true;
        s.speed = true;
        assert_eq!(s.param_count(5), 6);
    }

    #[test]
    fn unshared_layout_positions() {
        let mut a = Architecture::SWIM;
        a.sharing = Sharing::Unshared;
        a.turn = true;
        a.speed = true;
        let w = Weights::<8>::constant(a, 3).unwrap();
        let info = |i| w.param_info(i).unwrap();
        assert_eq!(
            info(0),
            ParamInfo {
                synapse: Synapse::Prop,
                module: Some(1),
                side: Some(Side::Dorsal)
            }
        );
        assert_eq!(
            info(3),
            ParamInfo {
                synapse: Synapse::Prop,
                module: Some(2),
                side: Some(Side::Ventral)
            }
        );
        assert_eq!(info(4).synapse, Synapse::Osc);
        assert_eq!(
            info(6),
            ParamInfo {
                synapse: Synapse::Ipsi,
                module: Some(0),
                side: Some(Side::Dorsal)
            }
        );
        assert_eq!(
            info(12),
            ParamInfo {
                synapse: Synapse::Contra,
                module: Some(0),
                side: Some(Side::Dorsal)
            }
        );
        assert_eq!(info(18).synapse, Synapse::Turn);
        assert_eq!(
            info(20),
            ParamInfo {
                synapse: Synapse::Speed,
                module: Some(0),
                side: Some(Side::Dorsal)
            }
        );
        assert_eq!(w.param_count(), 26);
        assert_eq!(
            w.param_info(26),
            Err(Error::ParamIndex {
                index: 26,
                count: 26
            })
        );
    }

    #[test]
    fn raw_past_zero_keeps_effective_sign() {
        let mut w = Weights::<4>::swim(3).unwrap();
        w.set_param(0, -0.3).unwrap(); // prop, excitatory
        w.set_param(3, 0.2).unwrap(); // contra, inhibitory
        assert_eq!(w.param(0).unwrap(), -0.3);
        assert_eq!(w.effective(0).unwrap(), 0.0);
        assert_eq!(w.effective(3).unwrap(), 0.0);
        w.set_param(3, -2.5).unwrap();
        assert_eq!(w.effective(3).unwrap(), -2.5);
    }

    #[test]
    fn non_finite_writes_change_nothing() {
        let mut w = Weights::<4>::swim(3).unwrap();
        let before = w;
        assert_eq!(
            w.set_param(1, f32::NAN),
            Err(Error::NonFiniteWeight { index: 1 })
        );
        assert_eq!(
            w.write_params(&[0.5, 0.5, f32::INFINITY, -0.5]),
            Err(Error::NonFiniteWeight { index: 2 })
        );
        assert_eq!(
            w.write_params(&[0.5; 3]),
            Err(Error::ParamCount {
                expected: 4,
                found: 3
            })
        );
        assert_eq!(w, before);
    }

    #[test]
    fn module_count_bounds() {
        assert_eq!(
            Weights::<4>::swim(0).unwrap_err(),
            Error::ModuleCount {
                requested: 0,
                capacity: 4
            }
        );
        assert!(Weights::<4>::swim(5).is_err());
        let mut w = Weights::<4>::swim(4).unwrap();
        assert!(w.set_modules(5).is_err());
        assert_eq!(w.modules(), 4);
        w.set_modules(1).unwrap();
        assert_eq!(w.modules(), 1);
    }

    #[test]
    fn growing_unshared_duplicates_tail() {
        let mut a = Architecture::SWIM;
        a.sharing = Sharing::Unshared;
        let mut w = Weights::<8>::new(a, 3, Init::Uniform, 7).unwrap();
        let tail_ipsi = w.synapse_weight(Synapse::Ipsi, 2, Side::Ventral).unwrap();
        let tail_prop = w.synapse_weight(Synapse::Prop, 2, Side::Dorsal).unwrap();
        w.set_modules(6).unwrap();
        for m in 3..6 {
            assert_eq!(
                w.synapse_weight(Synapse::Ipsi, m, Side::Ventral),
                Some(tail_ipsi)
            );
            assert_eq!(
                w.synapse_weight(Synapse::Prop, m, Side::Dorsal),
                Some(tail_prop)
            );
        }
        assert_eq!(w.param_count(), a.param_count(6));
    }

    #[test]
    fn init_schemes() {
        let mut a = Architecture::SWIM;
        // Uniform constrained: magnitudes in [0,1), correct signs.
        let w = Weights::<8>::new(a, 5, Init::Uniform, 1).unwrap();
        for i in 0..w.param_count() {
            let v = w.param(i).unwrap();
            let s = w.param_info(i).unwrap().synapse.sign();
            assert!(v.abs() < 1.0 && s.admits(v), "{i}: {v}");
        }
        // Same seed, same weights; other seed, other weights.
        assert_eq!(w, Weights::<8>::new(a, 5, Init::Uniform, 1).unwrap());
        assert_ne!(w, Weights::<8>::new(a, 5, Init::Uniform, 2).unwrap());
        // Same seed, same weights whatever the capacity.
        let small = Weights::<5>::new(a, 5, Init::Uniform, 1).unwrap();
        for i in 0..4 {
            assert_eq!(small.param(i), w.param(i));
        }
        // Unconstrained constant: each weight +-1.
        a.signs = SignConstraint::Unconstrained;
        a.sharing = Sharing::Unshared;
        let w = Weights::<8>::new(a, 5, Init::Constant, 3).unwrap();
        let mut negative = 0;
        for i in 0..w.param_count() {
            let v = w.param(i).unwrap();
            assert!(v == 1.0 || v == -1.0);
            assert_eq!(w.effective(i).unwrap(), v, "unconstrained is identity");
            negative += (v < 0.0) as usize;
        }
        assert!(
            negative > 0 && negative < 30,
            "signs are random: {negative}/30"
        );
    }

    #[test]
    fn from_effective_checks_everything() {
        const W: Weights<8> =
            match Weights::from_effective(Architecture::SWIM, 5, &[0.8, 1.2, 0.9, -1.1]) {
                Ok(w) => w,
                Err(_) => panic!("bad baked weights"),
            };
        assert_eq!(W.effective(3), Ok(-1.1));
        assert_eq!(W.param(0), Ok(0.8));
        let a = Architecture::SWIM;
        assert_eq!(
            Weights::<8>::from_effective(a, 5, &[-0.1, 1.0, 1.0, -1.0]),
            Err(Error::WrongSign { index: 0 })
        );
        assert_eq!(
            Weights::<8>::from_effective(a, 5, &[0.1, 1.0, f32::NAN, -1.0]),
            Err(Error::NonFiniteWeight { index: 2 })
        );
        assert_eq!(
            Weights::<8>::from_effective(a, 5, &[0.1, 1.0]),
            Err(Error::ParamCount {
                expected: 4,
                found: 2
            })
        );
        assert!(Weights::<4>::from_effective(a, 5, &[0.1, 1.0, 1.0, -1.0]).is_err());
        // Unshared round trip: read effective, rebuild, identical.
        let mut u = a;
        u.sharing = Sharing::Unshared;
        let w = Weights::<8>::new(u, 5, Init::Uniform, 9).unwrap();
        let mut flat = [0.0; 30];
        w.read_effective(&mut flat).unwrap();
        let back = Weights::<8>::from_effective(u, 5, &flat).unwrap();
        let mut again = [0.0; 30];
        back.read_effective(&mut again).unwrap();
        assert_eq!(flat, again);
    }
}
