//! The Control Suite swimmer: its MJCF for any N, the swim task, and the
//! target-reaching task's parts (`navigate`).

pub mod mjcf;
pub mod navigate;
pub mod task;

pub use task::{
    Start, SwimTask, TaskError, DESIRED_SPEED, EPISODE_STEPS, PHYSICS_STEPS_PER_CONTROL,
};
