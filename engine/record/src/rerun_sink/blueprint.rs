//! The layout a recording opens with.

/// The layout a recording opens with: the world large on the left (rooted at
/// `/` so the y-up flip on `world` applies), plots and the event log on the
/// right, and the time cursor following the newest step.
pub(super) fn default_blueprint() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, TextLogView, TimePanel, TimeSeriesView, Vertical};
    let plots = Vertical::new([
        TimeSeriesView::new("swarm").with_origin("/metrics/swarm").into(),
        TimeSeriesView::new("clearance (m)")
            .with_origin("/metrics/clearance")
            .into(),
        TimeSeriesView::new("speed (m/s)").with_origin("/metrics/speed").into(),
        TextLogView::new("events").with_origin("/events").into(),
    ]);
    let root = Horizontal::new([
        Spatial2DView::new("world")
            .with_origin("/")
            .with_contents(["/world/**"])
            .into(),
        plots.into(),
    ])
    .with_column_shares([2.5, 1.0]);
    Blueprint::new(root).with_auto_views(false).with_time_panel(
        TimePanel::new()
            .with_timeline("step")
            .with_play_state(rerun::blueprint::components::PlayState::Following),
    )
}
