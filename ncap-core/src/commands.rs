//! The command signals a controller's head modules take: turn right, turn
//! left and speed (paper §3.3). Their own module because both the
//! controller, which applies them, and the steering law, which computes
//! them, need the type, and neither should depend on the other for it.

/// The turn and speed command signals, each in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Commands {
    /// Right turn `r` (excites the dorsal head B-neuron).
    pub turn_right: f32,
    /// Left turn `l` (excites the ventral head B-neuron).
    pub turn_left: f32,
    /// Speed `s`: 1 full speed, 0 stop (`1 − s` inhibits every B-neuron).
    pub speed: f32,
}

impl Default for Commands {
    /// No turning, full speed.
    fn default() -> Self {
        Commands {
            turn_right: 0.0,
            turn_left: 0.0,
            speed: 1.0,
        }
    }
}
