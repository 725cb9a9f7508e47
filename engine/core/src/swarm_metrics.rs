//! Whole-swarm measures a behaviour computes each step (covered fraction,
//! spread, slot error, ...). Recorded in every MCAP frame under `metrics` and
//! drawn in Rerun as `metrics/swarm/<name>` series. Values persist until a
//! behaviour overwrites them.

use std::collections::BTreeMap;

use bevy_ecs::prelude::*;

/// Whole-swarm measures by name, as behaviours last set them. Kept in
/// keyframes, so a resumed run reports what the uninterrupted one does.
#[derive(Resource, Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SwarmMetrics(pub BTreeMap<String, f64>);

impl SwarmMetrics {
    /// Sets the measure `name` to `value`.
    pub fn set(&mut self, name: &str, value: f64) {
        match self.0.get_mut(name) {
            Some(slot) => *slot = value,
            None => {
                self.0.insert(name.to_owned(), value);
            }
        }
    }

    /// The measure `name`'s current value, if one was set.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied()
    }
}
