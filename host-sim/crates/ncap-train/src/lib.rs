//! # ncap-train — offline training
//!
//! OpenAI-ES ([`es`]), PPO and DDPG ([`rl`]), with checkpoints that make
//! interruption harmless and results independent of the thread count, over
//! threads or MPI ranks ([`ranks`]). Each algorithm implements
//! [`trainer::Trainer`]; the lifecycle around its loop (fresh start,
//! resume, MPI agreement, outputs) is written once in [`trainer`], what
//! the run directories share in [`run`], a run's wall and CPU time in
//! [`clock`], and `metrics.csv` comes from each algorithm's one row type
//! through [`metrics`].
//!
//! Above `ncap-sim` (the swimmer, the policies, the episode loop), whose
//! modules it names at its root as they were named when it was one crate
//! with them; below the lab and the `ncap` command. Training draws
//! nothing: a caller that wants `learning_curve.png` passes a plotter in
//! [`RunOptions::curve`].

#![deny(missing_docs)]

// The simulation layer's modules, as this crate's code names them.
use ncap_sim::{
    atomic, episode, eval, files, limits, mujoco, parallel, policy, random, swimmer, weights_file,
};

pub mod adam;
pub mod clock;
pub mod config;
pub mod es;
pub mod es_config;
pub mod family;
pub mod flags;
pub mod lock;
pub mod metrics;
pub mod process;
pub mod ranks;
pub mod rl;
pub mod run;
pub mod trainer;

/// The one list of trainers (a trainer is its module, declared above,
/// and its line here), handed to a generator macro as the policy families
/// are ([`ncap_sim::policy_families!`]): each entry is its doc,
/// its name, its [`trainer::Trainer`] and its name on the command line and in grids.
/// The command's `ncap train` subcommands and the grids' `algorithm`,
/// budgets and run configurations are generated from it, so a trainer is
/// its algorithm file and its line here.
#[macro_export]
macro_rules! trainers {
    ($generate:ident) => {
        $generate! {
            /// OpenAI-ES.
            Es($crate::es::Es) = "es",
            /// PPO.
            Ppo($crate::rl::ppo::Ppo) = "ppo",
            /// DDPG.
            Ddpg($crate::rl::ddpg::Ddpg) = "ddpg",
        }
    };
}

pub use config::{ConfigError, PolicyConfig};
pub use es::{resume, train, Checkpoint, MetricsRow};
pub use es_config::EsConfig;
pub use run::{MpiTiming, RunOptions, TrainError, TrainSummary};
