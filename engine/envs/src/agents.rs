//! The agents of a world: its `external` robots in id order, and the commands
//! given to them.

use swarmsim_behaviours::external::{External, ExternalCommand, ExternalMode};
use swarmsim_core::prelude::*;

use crate::error::EnvError;

/// One agent: its entity, id, name and limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// The robot's entity in its world.
    pub entity: Entity,
    /// The robot's stable id.
    pub id: RobotId,
    /// The robot's name from the scenario.
    pub name: String,
    /// Its kinematic limits (the action box).
    pub limits: KinematicLimits,
    /// Whether its actions are (v, omega) or a point velocity (ux, uy).
    pub mode: ExternalMode,
}

impl Agent {
    /// The lowest forward speed the robot accepts, m/s.
    pub fn v_min(&self) -> f64 {
        if self.limits.reverse { -self.limits.v_max } else { 0.0 }
    }

    /// The lowest and highest action: (v, omega), or (ux, uy) for a point-velocity robot.
    pub fn action_box(&self) -> ([f64; 2], [f64; 2]) {
        let l = &self.limits;
        match self.mode {
            ExternalMode::Unicycle => ([self.v_min(), -l.omega_max], [l.v_max, l.omega_max]),
            ExternalMode::Point => ([-l.v_max, -l.v_max], [l.v_max, l.v_max]),
        }
    }
}

/// Every externally driven robot of `world`, in id order.
pub fn agents_of(world: &mut World) -> Vec<Agent> {
    let mut query = world.query::<(Entity, &RobotId, &RobotName, &KinematicLimits, &External)>();
    let mut agents: Vec<Agent> = query
        .iter(world)
        .map(|(entity, id, name, limits, external)| Agent {
            entity,
            id: *id,
            name: name.0.clone(),
            limits: *limits,
            mode: external.mode,
        })
        .collect();
    agents.sort_by_key(|a| a.id);
    agents
}

/// Checks a command's numbers: finite, or the caller is told which one is not.
pub fn check_finite(what: &str, index: usize, values: &[f64]) -> Result<(), EnvError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(bad) => Err(EnvError::BadInput(format!(
            "{what}[{index}] is {bad}: commands must be finite numbers"
        ))),
        None => Ok(()),
    }
}

/// Sets `agent`'s held command to (v, omega), clipped to its limits.
pub fn command_unicycle(world: &mut World, agent: &Agent, v: f64, omega: f64) {
    let v = v.clamp(agent.v_min(), agent.limits.v_max);
    let omega = omega.clamp(-agent.limits.omega_max, agent.limits.omega_max);
    if let Some(mut command) = world.get_mut::<ExternalCommand>(agent.entity) {
        *command = ExternalCommand::Unicycle { v, omega };
    }
}

/// Sets `agent`'s held command from an action in its own mode, clipped to its action box.
pub fn command_action(world: &mut World, agent: &Agent, a: f64, b: f64) {
    let (low, high) = agent.action_box();
    let (a, b) = (a.clamp(low[0], high[0]), b.clamp(low[1], high[1]));
    match agent.mode {
        ExternalMode::Unicycle => command_unicycle(world, agent, a, b),
        ExternalMode::Point => command_point(world, agent, a, b),
    }
}

/// Sets `agent`'s held command to a world-frame point velocity.
pub fn command_point(world: &mut World, agent: &Agent, ux: f64, uy: f64) {
    if let Some(mut command) = world.get_mut::<ExternalCommand>(agent.entity) {
        *command = ExternalCommand::Point { ux, uy };
    }
}
