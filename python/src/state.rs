//! A world's state as Python sees it: numpy columns, one row per robot in id
//! order; the last step's events; the robots' names.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use swarmsim_behaviours::external::External;
use swarmsim_core::events::{ContactWith, EventKind, StepEvents};
use swarmsim_core::prelude::*;

/// Every robot's state as columns.
pub fn columns<'py>(py: Python<'py>, world: &mut World) -> PyResult<Bound<'py, PyDict>> {
    let mut query = world.query::<(
        &RobotId,
        &Pose,
        &Twist,
        &VelocityCommand,
        &RobotMeasures,
        &KinematicLimits,
        Option<&GoalRef>,
        Has<Halted>,
        Has<External>,
        &swarmsim_core::measures::Proximity,
    )>();
    let mut rows: Vec<_> = query.iter(world).collect();
    rows.sort_by_key(|r| *r.0);
    let goals: Vec<Option<DVec2>> = rows
        .iter()
        .map(|r| r.6.and_then(|g| world.get::<Goal>(g.0)).map(|g| g.position))
        .collect();
    let f = |get: &dyn Fn(usize) -> f64| (0..rows.len()).map(get).collect::<Vec<f64>>();
    let dict = PyDict::new(py);
    let put = |name: &str, values: Vec<f64>| dict.set_item(name, PyArray1::from_vec(py, values));
    dict.set_item("id", PyArray1::from_vec(py, rows.iter().map(|r| r.0.0).collect()))?;
    put("x", f(&|i| rows[i].1.position.x))?;
    put("y", f(&|i| rows[i].1.position.y))?;
    put("heading", f(&|i| rows[i].1.heading))?;
    put("v", f(&|i| rows[i].2.v))?;
    put("omega", f(&|i| rows[i].2.omega))?;
    put("cmd_v", f(&|i| rows[i].3.v))?;
    put("cmd_omega", f(&|i| rows[i].3.omega))?;
    put("path_length", f(&|i| rows[i].4.path_length))?;
    put("straight_line", f(&|i| rows[i].4.straight_line))?;
    put("distance_to_goal", f(&|i| rows[i].4.distance_to_goal))?;
    put("min_clearance", f(&|i| rows[i].4.min_clearance))?;
    put("min_separation", f(&|i| rows[i].4.min_separation))?;
    put("goal_x", f(&|i| goals[i].map_or(f64::NAN, |g| g.x)))?;
    put("goal_y", f(&|i| goals[i].map_or(f64::NAN, |g| g.y)))?;
    put("v_max", f(&|i| rows[i].5.v_max))?;
    put("omega_max", f(&|i| rows[i].5.omega_max))?;
    dict.set_item(
        "collisions",
        PyArray1::from_vec(py, rows.iter().map(|r| r.4.collisions).collect()),
    )?;
    let flags = |get: &dyn Fn(usize) -> bool| PyArray1::from_vec(py, (0..rows.len()).map(get).collect::<Vec<bool>>());
    dict.set_item("reached", flags(&|i| rows[i].4.reached))?;
    dict.set_item("halted", flags(&|i| rows[i].7))?;
    dict.set_item("external", flags(&|i| rows[i].8))?;
    // Current distances (the measures keep the smallest so far).
    put("clearance", f(&|i| rows[i].9.clearance))?;
    put("separation", f(&|i| rows[i].9.separation))?;
    Ok(dict)
}

/// The last step's events, in the order the recording logs them.
pub fn events<'py>(py: Python<'py>, world: &World) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for event in &world.resource::<StepEvents>().0 {
        let d = PyDict::new(py);
        d.set_item("step", event.step)?;
        d.set_item("robot", event.robot.0)?;
        d.set_item("description", event.describe())?;
        match &event.kind {
            EventKind::GoalReached => d.set_item("kind", "goal_reached")?,
            EventKind::Collision { with } => {
                d.set_item("kind", "collision")?;
                let with = match with {
                    ContactWith::Arena => "arena".to_owned(),
                    other => other.to_string(),
                };
                d.set_item("with", with)?;
            }
            EventKind::ModeSwitch { from, to } => {
                d.set_item("kind", "mode_switch")?;
                d.set_item("from", from)?;
                d.set_item("to", to)?;
            }
            EventKind::Note(text) => {
                d.set_item("kind", "note")?;
                d.set_item("text", text)?;
            }
        }
        list.append(d)?;
    }
    Ok(list)
}

/// Each robot's id, name, behaviour and model, in id order.
pub fn robots<'py>(py: Python<'py>, world: &mut World) -> PyResult<Bound<'py, PyList>> {
    let mut query = world.query::<(&RobotId, &RobotName, &BehaviourName, &RobotModel, Has<External>)>();
    let mut rows: Vec<_> = query.iter(world).collect();
    rows.sort_by_key(|r| *r.0);
    let list = PyList::empty(py);
    for (id, name, behaviour, model, external) in rows {
        let d = PyDict::new(py);
        d.set_item("id", id.0)?;
        d.set_item("name", &name.0)?;
        d.set_item("behaviour", &behaviour.0)?;
        d.set_item("model", model.name())?;
        d.set_item("external", external)?;
        list.append(d)?;
    }
    Ok(list)
}
