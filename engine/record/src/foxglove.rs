//! Foxglove's well-known schemas, protobuf-encoded, so a recording opens with
//! pictures in Foxglove. The message types and their descriptor sets come
//! from Foxglove's own SDK (`foxglove::schemas`); this module holds the few
//! constructors swarmsim draws with, and the encoding into a reused buffer.
//!
//! Protobuf rather than JSON: a 1,000-robot scene encodes several times
//! faster and in about a third of the bytes, which is most of what the
//! visual channels cost a recording (docs/benchmarks.md).

use foxglove::Encode;
pub use foxglove::schemas::line_primitive::Type as LineType;
pub use foxglove::schemas::log::Level as LogLevel;
pub use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms, LinePrimitive,
    Log, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use glam::DVec2;

use swarmsim_core::math;

mod wire;
pub use wire::{PrimitiveFields, encode_scene_update, encode_scene_update_with};

/// The schema of a Foxglove message type: name, encoding and descriptor set.
pub fn schema<T: Encode>() -> foxglove::Schema {
    T::get_schema().expect("Foxglove's well-known schemas are known")
}

/// The message encoding of every Foxglove channel.
pub const MESSAGE_ENCODING: &str = "protobuf";

/// Encodes `message` into `buffer`, replacing what was there, and returns the bytes.
pub fn encode<'a, T: Encode>(message: &T, buffer: &'a mut Vec<u8>) -> &'a [u8] {
    buffer.clear();
    wire::prost_into(buffer, message);
    buffer
}

/// Simulation time as a Foxglove timestamp.
pub fn time_from_nanos(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// A lifetime of zero: until replaced.
pub fn forever() -> Duration {
    Duration::new(0, 0)
}

/// An unfinished value (NaN or infinity) is drawn at 0.
fn finite(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

/// Pictures need no more than a tenth of a millimetre: rounding to a
/// power-of-two step (1/8192) zeroes the low mantissa bits, so the scene
/// compresses about a third smaller (`/world/state` keeps every value exact).
pub fn visual(x: f64) -> f64 {
    const STEP: f64 = 8192.0;
    math::round(finite(x) * STEP) / STEP
}

/// A Foxglove vector, each component rounded by [`visual`] (m).
pub fn vector(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 {
        x: visual(x),
        y: visual(y),
        z: visual(z),
    }
}

/// A Foxglove point, each coordinate rounded by [`visual`] (m).
pub fn point(x: f64, y: f64, z: f64) -> Point3 {
    Point3 {
        x: visual(x),
        y: visual(y),
        z: visual(z),
    }
}

/// Rotation by `heading` about +z.
pub fn yaw(heading: f64) -> Quaternion {
    let (s, c) = math::sin_cos(finite(heading) / 2.0);
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: visual(s),
        w: visual(c),
    }
}

/// A pose in the plane at height `z`, turned by `heading` about +z.
pub fn planar_pose(x: f64, y: f64, z: f64, heading: f64) -> Pose {
    Pose {
        position: Some(vector(x, y, z)),
        orientation: Some(yaw(heading)),
    }
}

/// A pose at a planar position with no rotation: for shapes that look the
/// same at any heading (a cylinder standing on the ground).
pub fn upright(x: f64, y: f64, z: f64) -> Pose {
    Pose {
        position: Some(vector(x, y, z)),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// An 8-bit RGBA colour as Foxglove's 0-1 components.
pub fn rgba(c: [u8; 4]) -> Color {
    let f = |v: u8| f64::from(v) / 255.0;
    Color {
        r: f(c[0]),
        g: f(c[1]),
        b: f(c[2]),
        a: f(c[3]),
    }
}

/// A planar line of one colour at height `z`.
pub fn line(kind: LineType, points: &[DVec2], z: f64, thickness: f64, color: [u8; 4]) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(planar_pose(0.0, 0.0, z, 0.0)),
        thickness,
        scale_invariant: false,
        points: points.iter().map(|p| point(p.x, p.y, 0.0)).collect(),
        color: Some(rgba(color)),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// An axis-aligned box (a sphere's or cube's extent) at a planar position.
pub fn sphere(centre: DVec2, size: Vector3, color: [u8; 4]) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(planar_pose(centre.x, centre.y, 0.0, 0.0)),
        size: Some(size),
        color: Some(rgba(color)),
    }
}

/// A cylinder standing on the plane (`z` is its centre's height).
pub fn cylinder(pose: Pose, diameter: f64, height: f64, color: Color) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: Some(pose),
        size: Some(vector(diameter, diameter, height)),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(color),
    }
}

/// An empty entity in the `world` frame that stays until replaced.
pub fn entity(id: &str, timestamp: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp),
        frame_id: "world".to_owned(),
        id: id.to_owned(),
        lifetime: Some(forever()),
        frame_locked: false,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;

    #[test]
    fn messages_round_trip_through_protobuf_and_carry_foxglove_schema_names() {
        let mut update = SceneUpdate::default();
        let mut e = entity("robots", time_from_nanos(1_500_000_000));
        e.cylinders.push(cylinder(
            planar_pose(1.0, 2.0, 0.1, 0.5),
            0.4,
            0.2,
            rgba([255, 0, 0, 255]),
        ));
        e.lines.push(line(
            LineType::LineLoop,
            &[DVec2::ZERO, DVec2::X],
            0.0,
            0.03,
            [0, 0, 0, 255],
        ));
        update.entities.push(e);
        let mut buffer = Vec::new();
        let back = SceneUpdate::decode(encode(&update, &mut buffer)).unwrap();
        assert_eq!(back, update);
        let e = &back.entities[0];
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 500_000_000)));
        assert_eq!(e.lines[0].r#type, LineType::LineLoop as i32);
        let q = e.cylinders[0].pose.unwrap().orientation.unwrap();
        assert!((q.z - math::sin(0.25)).abs() <= 1e-4 && (q.w - math::cos(0.25)).abs() <= 1e-4);
        assert_eq!(visual(1.0 + 1.0 / 8192.0 + 1e-9), 1.0 + 1.0 / 8192.0);
        let s = schema::<SceneUpdate>();
        assert_eq!(
            (s.name.as_str(), s.encoding.as_str()),
            ("foxglove.SceneUpdate", "protobuf")
        );
        assert!(!s.data.is_empty());
        assert_eq!(schema::<FrameTransforms>().name, "foxglove.FrameTransforms");
        assert_eq!(schema::<Log>().name, "foxglove.Log");
        // Nothing unfinished reaches a picture.
        assert_eq!(vector(f64::NAN, f64::INFINITY, 1.0), vector(0.0, 0.0, 1.0));
    }
}
