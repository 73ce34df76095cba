//! Offline training: OpenAI-ES ([`es`]), PPO and DDPG ([`rl`]), with
//! checkpoints that make interruption harmless and results independent of
//! the thread count. What the run directories share is in [`run`].

pub mod adam;
pub mod config;
pub mod es;
pub mod es_config;
pub mod lock;
pub mod rl;
pub mod run;

pub use config::{ConfigError, PolicyConfig};
pub use es::{resume, train, Checkpoint, MetricsRow};
pub use es_config::EsConfig;
pub use run::{RunOptions, TrainError, TrainSummary};
