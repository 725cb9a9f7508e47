//! # swarmsim-envs
//!
//! swarmsim as a learning environment. The agents are the robots whose
//! behaviour is `external`; [`observation`] turns a world into one row of
//! numbers per agent, [`reward`] scores a step, and [`batch`] steps many
//! independent worlds across threads, writing into caller-owned buffers (the
//! Python package's numpy arrays).

pub mod agents;
pub mod batch;
pub mod error;
pub mod observation;
pub mod reward;

pub use batch::{Batch, BatchConfig, StepBuffers};
pub use error::EnvError;
pub use observation::ObservationSpec;
pub use reward::RewardWeights;
