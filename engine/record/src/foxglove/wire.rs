//! Protobuf for the bulk of a scene update, written directly.
//!
//! A big swarm's picture is a thousand cylinders (or cubes) and a line of two
//! thousand points, four and five messages deep. prost works out a nested
//! message's length again at every level above it, so each leaf is measured
//! five or six times; at 1,000 robots that was 30% of the MCAP writer's
//! instructions in a moving swarm. Here every length is one sum of fixed
//! sizes, and the rest of the update (the entities' own fields, arrows,
//! texts) still goes through prost. A message's fields may come in any order and repeated
//! fields accumulate, so the bytes decode to exactly the update given; the
//! tests check that against prost's own decoding.

use foxglove::Encode;

use super::{
    Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, Vector3,
};

const FIXED64: u64 = 1;
const DELIMITED: u64 = 2;

fn varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// A message swarmsim writes without prost.
trait Wire {
    /// Encoded bytes, without a key or length.
    fn len(&self) -> usize;
    fn write(&self, buf: &mut Vec<u8>);
}

/// A `double` field: proto3 leaves zero out, as prost does.
fn double(buf: &mut Vec<u8>, field: u64, v: f64) {
    debug_assert!(field < 16, "a one-byte key");
    if v != 0.0 {
        // Nine bytes pushed as one array: `extend_from_slice` here is a call to
        // memcpy per value, which cost more than the rest of the encoding.
        let mut bytes = [(field << 3 | FIXED64) as u8; 9];
        bytes[1..].copy_from_slice(&v.to_le_bytes());
        buf.extend(bytes);
    }
}

fn double_len(v: f64) -> usize {
    if v != 0.0 { 9 } else { 0 }
}

/// A message field (a key below 16, so one byte).
fn nested(buf: &mut Vec<u8>, field: u64, message: &impl Wire) {
    varint(buf, field << 3 | DELIMITED);
    varint(buf, message.len() as u64);
    message.write(buf);
}

fn nested_len(message: &impl Wire) -> usize {
    let len = message.len();
    1 + varint_len(len as u64) + len
}

fn optional_len(message: &Option<impl Wire>) -> usize {
    message.as_ref().map_or(0, nested_len)
}

fn optional(buf: &mut Vec<u8>, field: u64, message: &Option<impl Wire>) {
    if let Some(m) = message {
        nested(buf, field, m);
    }
}

macro_rules! doubles {
    ($t:ty: $($field:ident = $tag:literal),+) => {
        impl Wire for $t {
            fn len(&self) -> usize {
                0 $(+ double_len(self.$field))+
            }
            fn write(&self, buf: &mut Vec<u8>) {
                $(double(buf, $tag, self.$field);)+
            }
        }
    };
}

doubles!(Vector3: x = 1, y = 2, z = 3);
doubles!(Point3: x = 1, y = 2, z = 3);
doubles!(Quaternion: x = 1, y = 2, z = 3, w = 4);
doubles!(Color: r = 1, g = 2, b = 3, a = 4);

impl Wire for Pose {
    fn len(&self) -> usize {
        optional_len(&self.position) + optional_len(&self.orientation)
    }
    fn write(&self, buf: &mut Vec<u8>) {
        optional(buf, 1, &self.position);
        optional(buf, 2, &self.orientation);
    }
}

impl Wire for CylinderPrimitive {
    fn len(&self) -> usize {
        optional_len(&self.pose)
            + optional_len(&self.size)
            + double_len(self.bottom_scale)
            + double_len(self.top_scale)
            + optional_len(&self.color)
    }
    fn write(&self, buf: &mut Vec<u8>) {
        optional(buf, 1, &self.pose);
        optional(buf, 2, &self.size);
        double(buf, 3, self.bottom_scale);
        double(buf, 4, self.top_scale);
        optional(buf, 5, &self.color);
    }
}

macro_rules! boxes {
    ($($t:ty),+) => {$(
        impl Wire for $t {
            fn len(&self) -> usize {
                optional_len(&self.pose) + optional_len(&self.size) + optional_len(&self.color)
            }
            fn write(&self, buf: &mut Vec<u8>) {
                optional(buf, 1, &self.pose);
                optional(buf, 2, &self.size);
                optional(buf, 3, &self.color);
            }
        }
    )+};
}

boxes!(CubePrimitive, SpherePrimitive);

/// A line: prost for its few fields, its points written here.
struct Line {
    head: LinePrimitive,
    points: Vec<Point3>,
}

impl Line {
    fn new(mut head: LinePrimitive) -> Self {
        let points = std::mem::take(&mut head.points);
        Self { head, points }
    }
}

impl Wire for Line {
    fn len(&self) -> usize {
        self.head.encoded_len().unwrap_or(0) + self.points.iter().map(nested_len).sum::<usize>()
    }
    fn write(&self, buf: &mut Vec<u8>) {
        prost_into(buf, &self.head);
        for p in &self.points {
            nested(buf, POINTS, p);
        }
    }
}

/// An entity: prost for its few fields, its bulky primitives written here.
struct Entity {
    head: SceneEntity,
    cubes: Vec<CubePrimitive>,
    spheres: Vec<SpherePrimitive>,
    cylinders: Vec<CylinderPrimitive>,
    lines: Vec<Line>,
}

impl Entity {
    fn new(mut head: SceneEntity) -> Self {
        Self {
            cubes: std::mem::take(&mut head.cubes),
            spheres: std::mem::take(&mut head.spheres),
            cylinders: std::mem::take(&mut head.cylinders),
            lines: std::mem::take(&mut head.lines).into_iter().map(Line::new).collect(),
            head,
        }
    }
}

fn repeated_len(messages: &[impl Wire]) -> usize {
    messages.iter().map(nested_len).sum()
}

fn repeated(buf: &mut Vec<u8>, field: u64, messages: &[impl Wire]) {
    for m in messages {
        nested(buf, field, m);
    }
}

impl Wire for Entity {
    fn len(&self) -> usize {
        self.head.encoded_len().unwrap_or(0)
            + repeated_len(&self.cubes)
            + repeated_len(&self.spheres)
            + repeated_len(&self.cylinders)
            + repeated_len(&self.lines)
    }
    fn write(&self, buf: &mut Vec<u8>) {
        prost_into(buf, &self.head);
        repeated(buf, CUBES, &self.cubes);
        repeated(buf, SPHERES, &self.spheres);
        repeated(buf, CYLINDERS, &self.cylinders);
        repeated(buf, LINES, &self.lines);
    }
}

/// `SceneEntity` field numbers of the primitives written here.
const CUBES: u64 = 8;
const SPHERES: u64 = 9;
const CYLINDERS: u64 = 10;
const LINES: u64 = 11;
/// `LinePrimitive.points`.
const POINTS: u64 = 5;
/// `SceneUpdate.entities`.
const ENTITIES: u64 = 2;

/// Appends `message` as prost encodes it.
pub(super) fn prost_into(buf: &mut Vec<u8>, message: &impl Encode) {
    // A Vec grows as needed, so encoding into one cannot run out of room.
    message
        .encode(buf)
        .unwrap_or_else(|e| unreachable!("protobuf into a Vec: {e}"));
}

/// `update` as protobuf bytes in `buffer` (replacing what was there).
pub fn encode_scene_update(update: SceneUpdate, buffer: &mut Vec<u8>) -> &[u8] {
    buffer.clear();
    let SceneUpdate { deletions, entities } = update;
    prost_into(
        buffer,
        &SceneUpdate {
            deletions,
            entities: Vec::new(),
        },
    );
    for e in entities {
        nested(buffer, ENTITIES, &Entity::new(e));
    }
    buffer
}

/// The bulky primitive fields of one entity, written as each robot comes
/// rather than gathered into messages first: a swarm's bodies and headings.
/// A cylinder's fields after its pose (size, scales and colour) are the same
/// for most robots, so each distinct set of them is encoded once and copied.
#[derive(Default)]
pub struct PrimitiveFields {
    cubes: Vec<u8>,
    cylinders: Vec<u8>,
    points: Vec<u8>,
    tails: Vec<([u64; 11], Vec<u8>)>,
}

/// Distinct cylinder tails kept: a swarm of many body sizes writes the rest in full.
const MAX_TAILS: usize = 16;

impl PrimitiveFields {
    /// Empties the fields for the next entity.
    pub fn clear(&mut self) {
        self.cubes.clear();
        self.cylinders.clear();
        self.points.clear();
    }

    /// Adds a cylinder, as a `SceneEntity.cylinders` entry.
    pub fn cylinder(&mut self, c: &CylinderPrimitive) {
        let (size, color) = (c.size.unwrap_or_default(), c.color.unwrap_or_default());
        let key = [
            u64::from(c.size.is_some()),
            size.x.to_bits(),
            size.y.to_bits(),
            size.z.to_bits(),
            c.bottom_scale.to_bits(),
            c.top_scale.to_bits(),
            u64::from(c.color.is_some()),
            color.r.to_bits(),
            color.g.to_bits(),
            color.b.to_bits(),
            color.a.to_bits(),
        ];
        let tail = |t: &mut Vec<u8>| {
            optional(t, 2, &c.size);
            double(t, 3, c.bottom_scale);
            double(t, 4, c.top_scale);
            optional(t, 5, &c.color);
        };
        let found = self.tails.iter().position(|(k, _)| *k == key);
        let found = found.or_else(|| {
            (self.tails.len() < MAX_TAILS).then(|| {
                let mut t = Vec::new();
                tail(&mut t);
                self.tails.push((key, t));
                self.tails.len() - 1
            })
        });
        let buf = &mut self.cylinders;
        match found {
            Some(i) => {
                let rest = &self.tails[i].1;
                varint(buf, CYLINDERS << 3 | DELIMITED);
                varint(buf, (optional_len(&c.pose) + rest.len()) as u64);
                optional(buf, 1, &c.pose);
                buf.extend_from_slice(rest);
            }
            None => nested(buf, CYLINDERS, c),
        }
    }

    /// Adds a cube, as a `SceneEntity.cubes` entry.
    pub fn cube(&mut self, c: &CubePrimitive) {
        nested(&mut self.cubes, CUBES, c);
    }

    /// Adds a point to the entity's one line.
    pub fn point(&mut self, p: &Point3) {
        nested(&mut self.points, POINTS, p);
    }
}

/// A scene update (without deletions) whose first entity is `head` (its
/// primitives left empty) with `fields`' cubes and cylinders and one line,
/// `line` (its points left empty) with `fields`' points, followed by
/// `others`: the bytes [`encode_scene_update`] gives for the same update.
pub fn encode_scene_update_with<'a>(
    head: &SceneEntity,
    fields: &PrimitiveFields,
    line: &LinePrimitive,
    others: Vec<SceneEntity>,
    buffer: &'a mut Vec<u8>,
) -> &'a [u8] {
    debug_assert!(head.cubes.is_empty() && head.cylinders.is_empty() && head.lines.is_empty());
    debug_assert!(head.spheres.is_empty() && line.points.is_empty());
    buffer.clear();
    let line_len = line.encoded_len().unwrap_or(0) + fields.points.len();
    let entity_len = head.encoded_len().unwrap_or(0)
        + fields.cubes.len()
        + fields.cylinders.len()
        + 1
        + varint_len(line_len as u64)
        + line_len;
    varint(buffer, ENTITIES << 3 | DELIMITED);
    varint(buffer, entity_len as u64);
    prost_into(buffer, head);
    buffer.extend_from_slice(&fields.cubes);
    buffer.extend_from_slice(&fields.cylinders);
    varint(buffer, LINES << 3 | DELIMITED);
    varint(buffer, line_len as u64);
    prost_into(buffer, line);
    buffer.extend_from_slice(&fields.points);
    for e in others {
        nested(buffer, ENTITIES, &Entity::new(e));
    }
    buffer
}

#[cfg(test)]
mod tests {
    use super::super::*;
    use super::*;
    use foxglove::Decode;

    /// Values that exercise the zero rule, negative zero, NaN-free extremes and long varints.
    fn value(k: usize) -> f64 {
        [0.0, -0.0, 1.5, -2.25e-9, 1e300, 123.456, -7.0][k % 7]
    }

    fn update(robots: usize) -> SceneUpdate {
        let mut e = entity("robots", time_from_nanos(12_345_678_901));
        let mut headings = line(LineType::LineList, &[], 0.0, 0.03, [255, 255, 255, 255]);
        for k in 0..robots {
            let pose = Pose {
                position: Some(Vector3 {
                    x: value(k),
                    y: value(k + 1),
                    z: value(k + 2),
                }),
                orientation: (k % 5 != 0).then(|| yaw(value(k + 3))),
            };
            e.cylinders.push(CylinderPrimitive {
                pose: Some(pose),
                size: (k % 3 != 0).then(|| vector(value(k), 0.4, value(k + 4))),
                bottom_scale: value(k + 5),
                top_scale: 1.0,
                color: Some(rgba([k as u8, 0, 255, 255])),
            });
            if k % 4 == 0 {
                e.cubes.push(CubePrimitive {
                    pose: Some(planar_pose(value(k), 1.0, 0.1, value(k + 1))),
                    size: Some(vector(0.5, 0.3, 0.2)),
                    color: None,
                });
            }
            if k % 2 == 0 {
                e.spheres.push(sphere(
                    glam::DVec2::new(value(k), 2.0),
                    vector(0.1, value(k), 0.1),
                    [1, 2, 3, 4],
                ));
            }
            headings.points.push(Point3 {
                x: value(k),
                y: value(k + 6),
                z: 0.22,
            });
        }
        e.lines.push(headings);
        e.spheres
            .push(sphere(glam::DVec2::new(1.0, 2.0), vector(0.1, 0.1, 0.1), [1, 2, 3, 4]));
        let mut layer = entity("layers/f2", time_from_nanos(5));
        layer
            .lines
            .push(line(LineType::LineLoop, &[glam::DVec2::ONE], 0.02, 0.02, [9, 9, 9, 9]));
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![e, layer, entity("empty", time_from_nanos(0))],
        }
    }

    #[test]
    fn a_scene_update_written_here_decodes_to_the_update_given() {
        for robots in [0, 1, 7, 1000] {
            let given = update(robots);
            let mut buffer = Vec::new();
            let back = SceneUpdate::decode(encode_scene_update(given.clone(), &mut buffer)).unwrap();
            assert_eq!(back, given, "{robots} robots");
            // Within a few bytes of prost's own encoding (fields in another order, same sizes).
            let mut theirs = Vec::new();
            assert_eq!(buffer.len(), encode(&given, &mut theirs).len(), "{robots} robots");
        }
    }

    #[test]
    fn varints_have_their_shortest_length() {
        for v in [0u64, 1, 127, 128, 16_383, 16_384, u64::from(u32::MAX), u64::MAX] {
            let mut buf = Vec::new();
            varint(&mut buf, v);
            assert_eq!(buf.len(), varint_len(v), "{v}");
        }
    }
}
