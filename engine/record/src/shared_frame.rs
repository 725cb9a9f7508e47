//! A step's frame as the sinks share it: made once, on whichever sink's
//! thread reads it first, so the simulation's thread only takes the snapshot.

use std::sync::LazyLock;

use swarmsim_core::capture::StepFrame;
use swarmsim_core::capture::frame::FrameSnapshot;

type Make = Box<dyn FnOnce() -> StepFrame + Send>;

/// One step's frame, assembled from its snapshot the first time it is read.
pub struct SharedFrame(LazyLock<StepFrame, Make>);

impl SharedFrame {
    /// The frame `snapshot` makes, assembled when first read.
    pub fn from_snapshot(snapshot: FrameSnapshot) -> Self {
        Self(LazyLock::new(Box::new(move || snapshot.assemble())))
    }

    /// A frame already made (one read back from a recording, say).
    pub fn ready(frame: StepFrame) -> Self {
        Self(LazyLock::new(Box::new(move || frame)))
    }
}

impl std::ops::Deref for SharedFrame {
    type Target = StepFrame;

    fn deref(&self) -> &StepFrame {
        &self.0
    }
}
