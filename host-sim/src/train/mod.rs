//! Offline training: OpenAI-ES with checkpoints that make interruption
//! harmless and results independent of the thread count.

pub mod adam;
pub mod config;
pub mod es;

pub use config::{ConfigError, EsConfig, InitName, PolicyConfig};
pub use es::{resume, train, Checkpoint, MetricsRow, RunOptions, TrainError, TrainSummary};
