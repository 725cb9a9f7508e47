//! Foxglove's well-known schemas (JSON encoding), so a recording opens with
//! pictures in Foxglove. Only the fields swarmsim draws are modelled; every
//! field of a primitive is always written, as Foxglove expects.

use crate::math;
use serde::Serialize;

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Duration {
    pub sec: i32,
    pub nsec: u32,
}

/// A lifetime of zero: until replaced.
pub const FOREVER: Duration = Duration { sec: 0, nsec: 0 };

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    /// Rotation by `heading` about +z.
    pub fn yaw(heading: f64) -> Self {
        let (s, c) = math::sin_cos(heading / 2.0);
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    pub fn planar(x: f64, y: f64, z: f64, heading: f64) -> Self {
        let (s, c) = math::sin_cos(finite(heading) / 2.0);
        Self {
            position: Vector3::planar(x, y, z),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: visual(s),
                w: visual(c),
            },
        }
    }
}

impl Vector3 {
    pub fn planar(x: f64, y: f64, z: f64) -> Self {
        Self {
            x: visual(x),
            y: visual(y),
            z: visual(z),
        }
    }
}

/// JSON has no NaN or infinity; an unfinished value is drawn at 0.
fn finite(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

/// Pictures need no more than 0.1 mm: rounding keeps the JSON short and quick
/// to write (the `/world/state` channel keeps every value exact).
pub fn visual(x: f64) -> f64 {
    (finite(x) * 1e4).round() / 1e4
}

/// Serialises a Foxglove message as JSON with numbers in fixed point.
pub fn to_json(value: &impl Serialize) -> Vec<u8> {
    let mut out = Vec::with_capacity(256);
    let mut serializer = serde_json::Serializer::with_formatter(&mut out, FixedPoint);
    // Foxglove messages are plain structs of numbers and strings: writing them to memory cannot fail.
    value
        .serialize(&mut serializer)
        .expect("Foxglove messages serialise to JSON");
    out
}

/// Writes numbers with at most four decimals, the precision [`visual`] keeps:
/// integer digits are several times quicker to write than the shortest
/// round-trip form, and a big swarm's scene is mostly numbers.
struct FixedPoint;

/// Past this many ten-thousandths an `i64` could overflow; such numbers use the general form.
const FIXED_POINT_LIMIT: f64 = 9.0e15;

impl serde_json::ser::Formatter for FixedPoint {
    fn write_f64<W: ?Sized + std::io::Write>(&mut self, writer: &mut W, value: f64) -> std::io::Result<()> {
        // serde_json writes non-finite numbers as null before it gets here.
        let scaled = (value * 1e4).round();
        if scaled.abs() >= FIXED_POINT_LIMIT {
            return serde_json::ser::CompactFormatter.write_f64(writer, value);
        }
        let n = scaled as i64;
        if n < 0 {
            writer.write_all(b"-")?;
        }
        let (whole, frac) = (n.unsigned_abs() / 10_000, n.unsigned_abs() % 10_000);
        writer.write_all(itoa::Buffer::new().format(whole).as_bytes())?;
        if frac != 0 {
            let digits = [
                b'.',
                digit(frac / 1000),
                digit(frac / 100),
                digit(frac / 10),
                digit(frac),
            ];
            // Trailing zero digits (at most three: `frac` is not zero).
            let zeros = usize::from(frac % 1000 == 0) + usize::from(frac % 100 == 0) + usize::from(frac % 10 == 0);
            writer.write_all(&digits[..5 - zeros])?;
        }
        Ok(())
    }

    fn write_f32<W: ?Sized + std::io::Write>(&mut self, writer: &mut W, value: f32) -> std::io::Result<()> {
        self.write_f64(writer, f64::from(value))
    }
}

fn digit(n: u64) -> u8 {
    b'0' + (n % 10) as u8
}

#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

impl Color {
    pub fn rgba(c: [u8; 4]) -> Self {
        let f = |v: u8| (f64::from(v) / 255.0 * 1000.0).round() / 1000.0;
        Self {
            r: f(c[0]),
            g: f(c[1]),
            b: f(c[2]),
            a: f(c[3]),
        }
    }
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Arrow {
    pub pose: Pose,
    pub shaft_length: f64,
    pub shaft_diameter: f64,
    pub head_length: f64,
    pub head_diameter: f64,
    pub color: Color,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Cube {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Cylinder {
    pub pose: Pose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Line {
    /// 0 line strip, 1 line loop, 2 line list.
    #[serde(rename = "type")]
    pub kind: u8,
    pub pose: Pose,
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Vector3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

/// Line kinds.
pub const LINE_STRIP: u8 = 0;
pub const LINE_LOOP: u8 = 1;
pub const LINE_LIST: u8 = 2;

impl Line {
    /// A planar line of one colour at height `z`.
    pub fn planar(kind: u8, points: &[glam::DVec2], z: f64, thickness: f64, color: [u8; 4]) -> Self {
        Self {
            kind,
            pose: Pose::planar(0.0, 0.0, z, 0.0),
            thickness,
            scale_invariant: false,
            points: points.iter().map(|p| Vector3::planar(p.x, p.y, 0.0)).collect(),
            color: Color::rgba(color),
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Text {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValue>,
    pub arrows: Vec<Arrow>,
    pub cubes: Vec<Cube>,
    pub spheres: Vec<Cube>,
    pub cylinders: Vec<Cylinder>,
    pub lines: Vec<Line>,
    pub triangles: Vec<()>,
    pub texts: Vec<Text>,
    pub models: Vec<()>,
}

impl SceneEntity {
    pub fn new(id: &str, timestamp: Time) -> Self {
        Self {
            timestamp,
            frame_id: "world".to_owned(),
            id: id.to_owned(),
            lifetime: FOREVER,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

#[derive(Serialize, Clone, Debug, PartialEq, Default)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

#[derive(Serialize, Clone, Debug, PartialEq, Default)]
pub struct FrameTransforms {
    pub transforms: Vec<FrameTransform>,
}

#[derive(Serialize, Clone, Debug, PartialEq)]
pub struct Log {
    pub timestamp: Time,
    /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
    pub level: u8,
    pub message: String,
    pub name: String,
    pub file: String,
    pub line: u32,
}

macro_rules! num {
    () => {
        r#"{"type":"number"}"#
    };
}
macro_rules! time { () => { r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"# } }
macro_rules! dur  { () => { r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"# } }
macro_rules! vec3 {
    () => {
        r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#
    };
}
macro_rules! quat { () => { r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"# } }
macro_rules! color { () => { r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"# } }
macro_rules! pose {
    () => {
        concat!(
            r#"{"type":"object","properties":{"position":"#,
            vec3!(),
            r#","orientation":"#,
            quat!(),
            "}}"
        )
    };
}
macro_rules! arr  { ($($x:tt)*) => { concat!(r#"{"type":"array","items":"#, $($x)*, "}") } }

pub const SCENE_UPDATE_SCHEMA: &str = concat!(
    r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"#,
    r#""deletions":"#,
    arr!(concat!(
        r#"{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","type":{"type":"integer"},"id":{"type":"string"}}}"#
    )),
    ",",
    r#""entities":"#,
    arr!(concat!(
        r#"{"type":"object","properties":{"#,
        r#""timestamp":"#,
        time!(),
        r#","frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":"#,
        dur!(),
        r#","frame_locked":{"type":"boolean"},"metadata":"#,
        arr!(r#"{"type":"object","properties":{"key":{"type":"string"},"value":{"type":"string"}}}"#),
        r#","arrows":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"pose":"#,
            pose!(),
            r#","shaft_length":"#,
            num!(),
            r#","shaft_diameter":"#,
            num!(),
            r#","head_length":"#,
            num!(),
            r#","head_diameter":"#,
            num!(),
            r#","color":"#,
            color!(),
            "}}"
        )),
        r#","cubes":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"pose":"#,
            pose!(),
            r#","size":"#,
            vec3!(),
            r#","color":"#,
            color!(),
            "}}"
        )),
        r#","spheres":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"pose":"#,
            pose!(),
            r#","size":"#,
            vec3!(),
            r#","color":"#,
            color!(),
            "}}"
        )),
        r#","cylinders":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"pose":"#,
            pose!(),
            r#","size":"#,
            vec3!(),
            r#","bottom_scale":"#,
            num!(),
            r#","top_scale":"#,
            num!(),
            r#","color":"#,
            color!(),
            "}}"
        )),
        r#","lines":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"type":{"type":"integer"},"pose":"#,
            pose!(),
            r#","thickness":"#,
            num!(),
            r#","scale_invariant":{"type":"boolean"},"points":"#,
            arr!(vec3!()),
            r#","color":"#,
            color!(),
            r#","colors":"#,
            arr!(color!()),
            r#","indices":{"type":"array","items":{"type":"integer","minimum":0}}}}"#
        )),
        r#","triangles":{"type":"array","items":{"type":"object"}},"models":{"type":"array","items":{"type":"object"}}"#,
        r#","texts":"#,
        arr!(concat!(
            r#"{"type":"object","properties":{"pose":"#,
            pose!(),
            r#","billboard":{"type":"boolean"},"font_size":"#,
            num!(),
            r#","scale_invariant":{"type":"boolean"},"color":"#,
            color!(),
            r#","text":{"type":"string"}}}"#
        )),
        "}}"
    )),
    "}}"
);

pub const FRAME_TRANSFORMS_SCHEMA: &str = concat!(
    r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{"transforms":"#,
    arr!(concat!(
        r#"{"type":"object","properties":{"timestamp":"#,
        time!(),
        r#","parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":"#,
        vec3!(),
        r#","rotation":"#,
        quat!(),
        "}}"
    )),
    "}}"
);

pub const LOG_SCHEMA: &str = concat!(
    r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":"#,
    time!(),
    r#","level":{"type":"integer","oneOf":[{"title":"UNKNOWN","const":0},{"title":"DEBUG","const":1},{"title":"INFO","const":2},{"title":"WARNING","const":3},{"title":"ERROR","const":4},{"title":"FATAL","const":5}]}"#,
    r#","message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}}}"#
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_json_named_for_foxglove() {
        for (schema, title) in [
            (SCENE_UPDATE_SCHEMA, "foxglove.SceneUpdate"),
            (FRAME_TRANSFORMS_SCHEMA, "foxglove.FrameTransforms"),
            (LOG_SCHEMA, "foxglove.Log"),
        ] {
            let v: serde_json::Value = serde_json::from_str(schema).expect("schema is JSON");
            assert_eq!(v["title"], title);
        }
    }

    #[test]
    fn numbers_are_written_in_fixed_point_to_four_decimals() {
        let json = |x: f64| String::from_utf8(to_json(&x)).unwrap();
        assert_eq!(json(0.0), "0");
        assert_eq!(json(-0.0), "0");
        assert_eq!(json(12.0), "12");
        assert_eq!(json(1.5), "1.5");
        assert_eq!(json(-1.2345), "-1.2345");
        assert_eq!(json(-0.0005), "-0.0005");
        assert_eq!(json(0.10004), "0.1");
        assert_eq!(json(1.23456), "1.2346");
        assert_eq!(json(f64::NAN), "null");
        assert_eq!(json(1e300), "1e+300");
        // Whatever is written reads back within half a ten-thousandth.
        for x in [0.00005, 123.45678, -98765.4321, 0.999_96, 1e12 + 0.5] {
            let back: f64 = serde_json::from_slice(&to_json(&x)).unwrap();
            assert!((back - x).abs() <= 0.5e-4 + x.abs() * 1e-15, "{x} -> {back}");
        }
    }

    #[test]
    fn messages_carry_every_field_the_schema_names() {
        let entity = SceneEntity::new("robots", Time::from_nanos(1_500_000_000));
        let json = serde_json::to_value(SceneUpdate {
            deletions: vec![],
            entities: vec![entity],
        })
        .unwrap();
        let schema: serde_json::Value = serde_json::from_str(SCENE_UPDATE_SCHEMA).unwrap();
        let entity_fields = schema["properties"]["entities"]["items"]["properties"]
            .as_object()
            .unwrap();
        for field in entity_fields.keys() {
            assert!(json["entities"][0].get(field).is_some(), "missing {field}");
        }
        assert_eq!(json["entities"][0]["timestamp"]["nsec"], 500_000_000);
    }
}
