//! Things that happen during a step: goal reached, collisions, mode switches.
//! Collected per step into [`StepEvents`] and sorted before recording, so the
//! log order never depends on which system or thread wrote first.

use bevy_ecs::prelude::*;

use crate::components::{ObstacleId, RobotId};

/// What a robot touched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
pub enum ContactWith {
    /// A static obstacle, by id.
    Obstacle(ObstacleId),
    /// Another robot, by id.
    Robot(RobotId),
    /// The arena's edge (when `walls = true`).
    Arena,
}

impl std::fmt::Display for ContactWith {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ContactWith::Obstacle(id) => write!(f, "obstacle {}", id.0),
            ContactWith::Robot(id) => write!(f, "robot {}", id.0),
            ContactWith::Arena => write!(f, "the arena wall"),
        }
    }
}

/// What happened in a [`SimEvent`].
#[derive(Clone, Debug, PartialEq)]
pub enum EventKind {
    /// The robot came within its goal tolerance for the first time.
    GoalReached,
    /// The robot began touching something.
    Collision {
        /// What it touched.
        with: ContactWith,
    },
    /// A behaviour changed mode (names are the behaviour's own).
    ModeSwitch {
        /// The mode left.
        from: String,
        /// The mode entered.
        to: String,
    },
    /// Free text from a behaviour.
    Note(String),
}

/// Something that happened to one robot during a step.
#[derive(Clone, Debug, PartialEq)]
pub struct SimEvent {
    /// The step it happened on.
    pub step: u64,
    /// The robot it happened to.
    pub robot: RobotId,
    /// What happened.
    pub kind: EventKind,
}

impl SimEvent {
    fn rank(&self) -> u8 {
        match self.kind {
            EventKind::Collision { .. } => 0,
            EventKind::GoalReached => 1,
            EventKind::ModeSwitch { .. } => 2,
            EventKind::Note(_) => 3,
        }
    }

    /// The event's place in the canonical order, in the bits above the low 32:
    /// robot, then kind, then (collisions) what was touched, as [`ContactWith`] orders it.
    fn canonical_key(&self) -> u128 {
        let detail = match self.kind {
            EventKind::Collision { with } => match with {
                ContactWith::Obstacle(id) => u64::from(id.0),
                ContactWith::Robot(id) => 1 << 32 | u64::from(id.0),
                ContactWith::Arena => 2 << 32,
            },
            _ => 0,
        };
        u128::from(self.robot.0) << 96 | u128::from(self.rank()) << 88 | u128::from(detail) << 32
    }

    /// One line for logs and the text timeline.
    pub fn describe(&self) -> String {
        match &self.kind {
            EventKind::GoalReached => format!("robot {} reached its goal", self.robot.0),
            EventKind::Collision { with } => format!("robot {} collided with {with}", self.robot.0),
            EventKind::ModeSwitch { from, to } => {
                format!("robot {} switched from {from} to {to}", self.robot.0)
            }
            EventKind::Note(text) => format!("robot {}: {text}", self.robot.0),
        }
    }
}

/// The events of the current step.
#[derive(Resource, Default, Debug)]
pub struct StepEvents(pub Vec<SimEvent>);

impl StepEvents {
    /// Adds an event (the step's events are sorted before recording).
    pub fn push(&mut self, event: SimEvent) {
        self.0.push(event);
    }
}

/// Puts the step's events in a canonical order: by robot, then kind, then
/// detail. Equal keys keep the order systems wrote them: each event's key
/// ends with its place, so the keys are unique and an unstable sort of
/// integers gives the stable sort's order.
pub fn sort_step_events(mut events: ResMut<StepEvents>) {
    let events = &mut events.0;
    if events.len() < 2 {
        return;
    }
    let Ok(places) = u32::try_from(events.len()) else {
        events.sort_by_key(SimEvent::canonical_key);
        return;
    };
    let mut keys: Vec<u128> = (0..places)
        .zip(events.iter())
        .map(|(at, e)| e.canonical_key() | u128::from(at))
        .collect();
    sort_keys(&mut keys);
    // Each place takes the event its key came from, moved in place a cycle
    // of places at a time: no second list of events.
    let mut from: Vec<u32> = keys.iter().map(|&key| key as u32).collect();
    for start in 0..from.len() {
        let mut at = start;
        while from[at] != MOVED {
            let next = from[at] as usize;
            from[at] = MOVED;
            if next != start {
                events.swap(at, next);
            }
            at = next;
        }
    }
}

/// A place whose event is in order (no place is this large: there are fewer events).
const MOVED: u32 = u32::MAX;

/// The robot a canonical key belongs to (its top 32 bits).
fn robot_of(key: u128) -> u32 {
    (key >> 96) as u32
}

/// Sorts unique canonical keys. When the robots' ids span at most
/// [`COUNTED_SPAN`] times as many places as there are keys (a swarm that
/// collides as it moves has an event for a robot in four or so), the keys
/// are counted out by robot, in one pass over them and one over the robots,
/// and then each robot's few keys are sorted among themselves, which takes
/// time in proportion to the keys and robots where a comparison sort takes
/// more a key the more keys there are. Keys of sparser robots, and fewer
/// than 64, are sorted by comparison (on the pool, for many).
fn sort_keys(keys: &mut Vec<u128>) {
    let span = keys.iter().map(|&k| robot_of(k) as usize + 1).max().unwrap_or(0);
    if keys.len() < 64 || span > COUNTED_SPAN * keys.len() {
        crate::parallel::sort_unique(keys);
        return;
    }
    let robots: Vec<u32> = keys.iter().map(|&k| robot_of(k)).collect();
    let mut by_robot = vec![0; keys.len()];
    crate::spatial::counting_sort(&robots, span, &mut Vec::new(), |item, at| by_robot[at] = keys[item]);
    for one_robots in by_robot.chunk_by_mut(|a, b| robot_of(*a) == robot_of(*b)) {
        one_robots.sort_unstable();
    }
    *keys = by_robot;
}

/// How many robot ids a key may stand for before [`sort_keys`] sorts by comparison.
const COUNTED_SPAN: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The canonical order as the documentation states it, for a stable sort.
    fn canonical_order(a: &SimEvent, b: &SimEvent) -> std::cmp::Ordering {
        (a.robot, a.rank())
            .cmp(&(b.robot, b.rank()))
            .then_with(|| match (&a.kind, &b.kind) {
                (EventKind::Collision { with: x }, EventKind::Collision { with: y }) => x.cmp(y),
                _ => std::cmp::Ordering::Equal,
            })
    }

    #[test]
    fn many_events_sort_as_a_stable_sort_would() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let kinds = |rng: &mut rand_chacha::ChaCha8Rng| match rng.random_range(0..7) {
            0 => EventKind::GoalReached,
            1 => EventKind::Note(format!("n{}", rng.random_range(0..3))),
            2 => EventKind::ModeSwitch {
                from: "a".into(),
                to: format!("m{}", rng.random_range(0..3)),
            },
            3 => EventKind::Collision {
                with: ContactWith::Arena,
            },
            4 => EventKind::Collision {
                with: ContactWith::Robot(RobotId(rng.random_range(0..3))),
            },
            _ => EventKind::Collision {
                with: ContactWith::Obstacle(ObstacleId([0, 1, 2, u32::MAX][rng.random_range(0..4)])),
            },
        };
        // Counted out by robot where the ids span few places a key, sorted whole elsewhere.
        for (count, robots) in [
            (1, 5),
            (10, 5),
            (300, 1),
            (500, 100),
            (2000, 30_000),
            (3000, 4000),
            (5000, u32::MAX),
        ] {
            let events: Vec<SimEvent> = (0..count)
                .map(|_| SimEvent {
                    step: 1,
                    robot: RobotId(rng.random_range(0..robots)),
                    kind: kinds(&mut rng),
                })
                .collect();
            let mut want = events.clone();
            want.sort_by(canonical_order);
            // On a pool too, where many events sort in parallel.
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut world = bevy_ecs::world::World::new();
                world.insert_resource(StepEvents(events.clone()));
                pool.install(|| world.run_system_cached(sort_step_events).unwrap());
                assert_eq!(
                    world.resource::<StepEvents>().0,
                    want,
                    "{count} events of {robots} robots on {threads} threads"
                );
            }
        }
    }
}
