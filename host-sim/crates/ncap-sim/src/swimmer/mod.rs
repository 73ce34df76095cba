//! The Control Suite swimmer: its MJCF for any N and its two tasks, swim
//! and navigate (target reaching, whose parts are in [`navigate`]).

pub mod mjcf;
pub mod navigate;
pub mod scenario;
pub mod task;

pub use scenario::{derive_seed, EpisodeStarts, Scenario};
pub use task::{
    parse_task_flag, Start, SwimTask, Task, TaskError, DESIRED_SPEED, EPISODE_STEPS,
    PHYSICS_STEPS_PER_CONTROL,
};
