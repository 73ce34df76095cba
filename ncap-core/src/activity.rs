//! Every unit's activity after a step, for interpretability (paper §4.4),
//! stored in fixed arrays inside the controller: reading it allocates nothing.

/// One module's units after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ModuleActivity {
    /// Dorsal proprioceptive input `q^d` this module sensed (0 for the head).
    pub qd: f32,
    /// Ventral proprioceptive input `q^v` this module sensed (0 for the head).
    pub qv: f32,
    /// Dorsal B-neuron `b^d`.
    pub bd: f32,
    /// Ventral B-neuron `b^v`.
    pub bv: f32,
    /// Dorsal muscle `m^d`.
    pub md: f32,
    /// Ventral muscle `m^v`.
    pub mv: f32,
}

impl ModuleActivity {
    /// The module's action `m^d − m^v`.
    pub fn action(&self) -> f32 {
        self.md - self.mv
    }
}

/// All unit activities of the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Activity<const CAP: usize> {
    // First, so the controller's hot stores use small offsets.
    pub(crate) units: [ModuleActivity; CAP],
    pub(crate) step: u64,
    pub(crate) modules: usize,
    pub(crate) od: f32,
    pub(crate) ov: f32,
}

impl<const CAP: usize> Activity<CAP> {
    pub(crate) const fn new(modules: usize) -> Self {
        Activity {
            modules,
            step: 0,
            od: 0.0,
            ov: 0.0,
            units: [ModuleActivity {
                qd: 0.0,
                qv: 0.0,
                bd: 0.0,
                bv: 0.0,
                md: 0.0,
                mv: 0.0,
            }; CAP],
        }
    }

    /// Number of modules that were stepped.
    pub fn modules(&self) -> usize {
        self.modules
    }

    /// The oscillator step counter value the activities belong to.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// The oscillator outputs `(o^d, o^v)`.
    pub fn oscillator(&self) -> (f32, f32) {
        (self.od, self.ov)
    }

    /// Module `i`'s units, or `None` past the module count.
    pub fn module(&self, i: usize) -> Option<&ModuleActivity> {
        self.units[..self.modules.min(CAP)].get(i)
    }

    /// All stepped modules, head first.
    pub fn modules_iter(&self) -> impl Iterator<Item = &ModuleActivity> {
        self.units[..self.modules.min(CAP)].iter()
    }
}
