//! The Control Suite swimmer: its MJCF for any N, and the swim task.

pub mod mjcf;
pub mod task;

pub use task::{
    Start, SwimTask, TaskError, DESIRED_SPEED, EPISODE_STEPS, PHYSICS_STEPS_PER_CONTROL,
};
