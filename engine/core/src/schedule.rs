//! The fixed-step schedule: one step is one run of [`StepSchedule`], whose
//! phases run in a fixed order. Behaviours add systems to phases and never
//! order themselves against another behaviour's systems.

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor};

/// The schedule that advances the world by one step.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct StepSchedule;

/// The ordered phases of a step.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Read sensors.
    Sense,
    /// Choose what to do (modes, assignments, targets).
    Decide,
    /// Turn decisions into velocity commands.
    Act,
    /// Apply limits and move the robots (engine).
    Integrate,
    /// Collisions and per-robot measures (engine first, then behaviours' measures).
    Measure,
    /// State hash, then recorders.
    Record,
}

/// Simulation time. `step` counts completed steps; during a schedule run it is
/// the number of the step being computed (1-based), so `time()` is the time at
/// the end of that step. Time is always `step x dt`: there is no wall clock in a run.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct SimClock {
    /// Completed steps; while the schedule runs, the 1-based number of the step being computed.
    pub step: u64,
    /// Step length, s.
    pub dt: f64,
}

impl SimClock {
    /// Simulation time at the end of step `step`, s (`step x dt`).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }
}

/// Builds an empty step schedule with the phases chained. It runs on the
/// single-threaded executor: data parallelism lives inside systems (rayon,
/// writing per entity only), which keeps results independent of thread count.
/// Ambiguity detection is an error: two systems whose data access conflicts
/// must have an order, so a new behaviour cannot make results depend on how
/// the schedule happens to sort (`SimBuilder::add_systems` orders plugins).
pub fn new_step_schedule() -> Schedule {
    let mut schedule = Schedule::new(StepSchedule);
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    schedule.configure_sets(
        (
            Phase::Sense,
            Phase::Decide,
            Phase::Act,
            Phase::Integrate,
            Phase::Measure,
            Phase::Record,
        )
            .chain(),
    );
    schedule
}
