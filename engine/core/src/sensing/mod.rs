//! Sensors. Sonar rings (P3-DX 16, Amigo 8, or a scenario's own) are child
//! entities of their robot with a mount pose; each reading is the nearest
//! echo in the sonar's cone, sampled with several rays.

pub mod raycast;
pub mod sonar;

pub use sonar::{SonarModel, SonarPose, SonarReadings, SonarRing, SonarRng, draw_sonars, read_sonars};
