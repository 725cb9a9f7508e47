//! The behaviours' visual layers: arrows, line strips and points.

use glam::Vec2;

use super::*;

impl Logger {
    pub(super) fn log_layers(&self, frame: &StepFrame) -> Result<()> {
        for (name, layer) in &frame.layers.0 {
            let base = format!("world/layers/{name}");
            let (o, v, c): (Vec<Vec2>, Vec<Vec2>, Vec<[u8; 4]>) = layer
                .arrows
                .iter()
                .map(|(o, v, c)| (v2(*o), v2(*v), *c))
                .fold((vec![], vec![], vec![]), |mut acc, x| {
                    acc.0.push(x.0);
                    acc.1.push(x.1);
                    acc.2.push(x.2);
                    acc
                });
            self.rec
                .log(
                    format!("{base}/arrows"),
                    &rerun::Arrows2D::from_vectors(v).with_origins(o).with_colors(c),
                )
                .map_err(rerun_error)?;
            let strips = layer.strips.iter().map(|(p, closed, _)| {
                if *closed {
                    ring(p)
                } else {
                    p.iter().map(|x| v2(*x)).collect()
                }
            });
            let colors = layer.strips.iter().map(|(_, _, c)| *c);
            self.rec
                .log(
                    format!("{base}/lines"),
                    &rerun::LineStrips2D::new(strips).with_colors(colors).with_radii([0.01]),
                )
                .map_err(rerun_error)?;
            let points = rerun::Points2D::new(layer.points.iter().map(|(p, _, _)| v2(*p)))
                .with_radii(layer.points.iter().map(|(_, r, _)| *r as f32))
                .with_colors(layer.points.iter().map(|(_, _, c)| *c));
            self.rec.log(format!("{base}/points"), &points).map_err(rerun_error)?;
        }
        Ok(())
    }
}
