//! Whole-swarm measures a behaviour computes each step (covered fraction,
//! spread, slot error, ...). Recorded in every MCAP frame under `metrics` and
//! drawn in Rerun as `metrics/swarm/<name>` series. Values persist until a
//! behaviour overwrites them.

use std::collections::BTreeMap;

use bevy_ecs::prelude::*;

#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct SwarmMetrics(pub BTreeMap<String, f64>);

impl SwarmMetrics {
    pub fn set(&mut self, name: &str, value: f64) {
        match self.0.get_mut(name) {
            Some(slot) => *slot = value,
            None => {
                self.0.insert(name.to_owned(), value);
            }
        }
    }

    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied()
    }
}
