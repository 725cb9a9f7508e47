//! Behaviours' own picture layers: force arrows, field outlines, rays,
//! assignment lines. A behaviour pushes shapes into [`VisualLayers`] during a
//! step; the recorders draw every layer (Rerun entity `world/layers/<name>`,
//! Foxglove scene entity `layers/<name>`). Cleared at the start of each step.

use std::collections::BTreeMap;

use bevy_ecs::prelude::*;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// RGBA, 0-255.
pub type Rgba = [u8; 4];

/// One named layer's shapes for the current step, in world coordinates (m).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Arrows as (origin, vector, colour).
    pub arrows: Vec<(DVec2, DVec2, Rgba)>,
    /// Polylines as (points, closed, colour).
    pub strips: Vec<(Vec<DVec2>, bool, Rgba)>,
    /// Points as (position, radius, colour).
    pub points: Vec<(DVec2, f64, Rgba)>,
}

/// This step's layers, by name (sorted, so recordings list them in a fixed order).
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VisualLayers(pub BTreeMap<String, Layer>);

impl VisualLayers {
    /// The layer called `name`, created on first use.
    pub fn layer(&mut self, name: &str) -> &mut Layer {
        if !self.0.contains_key(name) {
            self.0.insert(name.to_owned(), Layer::default());
        }
        self.0.get_mut(name).expect("inserted above")
    }

    /// Adds an arrow from `origin` along `vector` to the layer called `layer`.
    pub fn arrow(&mut self, layer: &str, origin: DVec2, vector: DVec2, color: Rgba) {
        self.layer(layer).arrows.push((origin, vector, color));
    }

    /// Adds a polyline through `points` (a closed loop when `closed`) to the layer called `layer`.
    pub fn strip(&mut self, layer: &str, points: Vec<DVec2>, closed: bool, color: Rgba) {
        self.layer(layer).strips.push((points, closed, color));
    }

    /// Adds a point of `radius` m at `position` to the layer called `layer`.
    pub fn point(&mut self, layer: &str, position: DVec2, radius: f64, color: Rgba) {
        self.layer(layer).points.push((position, radius, color));
    }

    /// Empties every layer but keeps its name, so a viewer clears a layer that draws nothing this step.
    pub fn clear(&mut self) {
        // Keep the names so a layer that draws nothing this step is cleared in the viewer too.
        for layer in self.0.values_mut() {
            *layer = Layer::default();
        }
    }
}

/// Whether any recorder wants layers; behaviours can skip drawing when not.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LayersWanted(pub bool);
