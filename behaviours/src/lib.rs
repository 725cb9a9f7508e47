//! # swarmsim-behaviours
//!
//! One folder per behaviour. Each is a [`SimPlugin`] that registers its
//! parameters under a scenario name and adds systems to engine phases.
//! [`all_plugins`] is the list the command line runs with.

use std::sync::Arc;

use swarmsim_core::plugin::SimPlugin;

pub mod dispersion;
pub mod external;
pub mod f2;
pub mod formation;
pub mod go_to_goal;
pub mod platoon;
pub mod point_control;
pub mod potential_field;
pub mod sonar_platoon;
pub mod threshold;

/// Every behaviour this crate ships, for [`swarmsim_core::sim::Engine::new`].
pub fn all_plugins() -> Vec<Arc<dyn SimPlugin>> {
    vec![
        Arc::new(go_to_goal::GoToGoalPlugin),
        Arc::new(f2::F2Plugin),
        Arc::new(potential_field::PotentialFieldPlugin),
        Arc::new(dispersion::DispersionPlugin),
        Arc::new(formation::FormationPlugin),
        Arc::new(platoon::PlatoonPlugin),
        Arc::new(threshold::ThresholdPlugin),
        Arc::new(sonar_platoon::SonarPlatoonPlugin),
        Arc::new(external::ExternalPlugin),
    ]
}
