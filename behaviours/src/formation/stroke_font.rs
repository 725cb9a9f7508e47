//! `stroke_font`: a small built-in single-stroke font that turns text into
//! target points, so a swarm can spell words by driving to them.
//!
//! Each glyph is a set of polylines on a box [`GLYPH_WIDTH`] wide and
//! [`GLYPH_HEIGHT`] tall (y up, origin at the bottom left). Curves are stored
//! as polylines so that nothing here calls trigonometry at run time: the table
//! is literal data and the arithmetic is only `+ - * /` and `sqrt`, so every
//! result is the same bits on every platform.
//!
//! Where one stroke ends against another (the bar of an `E`, the stem of a
//! `T`) it stops [`JUNCTION_GAP`] short, so that the two strokes never place
//! points on top of each other when sampled.

use std::error::Error;
use std::fmt;

/// Width of the glyph box, in glyph units.
pub const GLYPH_WIDTH: f64 = 4.0;
/// Height of the glyph box, in glyph units; `text_strokes` scales this to the requested height.
pub const GLYPH_HEIGHT: f64 = 6.0;
/// Horizontal space between neighbouring glyph boxes, in glyph units.
pub const LETTER_GAP: f64 = 1.0;
/// How far short a stroke stops where it runs into another stroke, in glyph units.
pub const JUNCTION_GAP: f64 = 0.4;

/// One glyph: a list of polylines, each a list of vertices in glyph units.
pub type Glyph = &'static [&'static [(f64, f64)]];

/// Turns sharper than this (cosine of 40 degrees between successive segments) are corners,
/// which always get a point of their own so that the two arms are not sampled too close together.
/// Arcs in the table turn by at most about 12 degrees per vertex, so they never count.
const CORNER_COS: f64 = 0.766_044_443_118_978;

/// Why text could not be turned into strokes or points.
#[derive(Clone, Debug, PartialEq)]
pub enum FontError {
    /// The text contains a character the font has no glyph for.
    UnsupportedChar {
        /// The offending character.
        ch: char,
        /// Its position in the text, counted in characters from 0.
        index: usize,
    },
    /// The requested glyph height is not a positive finite number.
    InvalidHeight(f64),
    /// The text has no visible glyphs (it is empty or all spaces), so there is nothing to put points on.
    NothingToDraw,
}

impl fmt::Display for FontError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnsupportedChar { ch, index } => {
                write!(
                    f,
                    "unsupported character {ch:?} at index {index} (the font has A-Z, 0-9 and space)"
                )
            }
            Self::InvalidHeight(h) => write!(f, "text height must be positive and finite, got {h}"),
            Self::NothingToDraw => write!(f, "text has no visible characters to place points on"),
        }
    }
}

impl Error for FontError {}

/// The glyph for `c`, or `None` if the font does not have it.
///
/// Covers `A`-`Z`, `0`-`9` and space (an empty glyph); lowercase letters map to uppercase.
pub fn glyph(c: char) -> Option<Glyph> {
    let c = c.to_ascii_uppercase();
    let index = match c {
        'A'..='Z' => c as usize - 'A' as usize,
        '0'..='9' => 26 + (c as usize - '0' as usize),
        ' ' => 36,
        _ => return None,
    };
    Some(GLYPHS[index].1)
}

/// The polylines of `text` laid out on one line, in metres (or whatever unit `height` is in).
///
/// Glyphs are scaled so the glyph box is `height` tall, placed [`LETTER_GAP`] (scaled) apart, and
/// the whole drawing is shifted so the centre of its bounding box is at the origin. Spaces take
/// up a glyph box but draw nothing, so leading and trailing spaces do not move the drawing.
///
/// # Errors
///
/// [`FontError::UnsupportedChar`] for the first character without a glyph, and
/// [`FontError::InvalidHeight`] unless `height` is positive and finite.
pub fn text_strokes(text: &str, height: f64) -> Result<Vec<Vec<(f64, f64)>>, FontError> {
    if !(height.is_finite() && height > 0.0) {
        return Err(FontError::InvalidHeight(height));
    }
    let mut strokes = Vec::new();
    for (index, ch) in text.chars().enumerate() {
        let g = glyph(ch).ok_or(FontError::UnsupportedChar { ch, index })?;
        let x0 = index as f64 * (GLYPH_WIDTH + LETTER_GAP);
        strokes.extend(
            g.iter()
                .map(|s| s.iter().map(|&(x, y)| (x0 + x, y)).collect::<Vec<_>>()),
        );
    }
    let Some((min, max)) = bounding_box(strokes.iter().flatten().copied()) else {
        return Ok(strokes);
    };
    let centre = ((min.0 + max.0) * 0.5, (min.1 + max.1) * 0.5);
    let scale = height / GLYPH_HEIGHT;
    for p in strokes.iter_mut().flatten() {
        *p = ((p.0 - centre.0) * scale, (p.1 - centre.1) * scale);
    }
    Ok(strokes)
}

/// Exactly `n` points spread evenly by arc length along `strokes`.
///
/// Points are shared out between strokes in proportion to their length (largest remainder,
/// ties to the earlier stroke). Within a stroke, both ends and every sharp corner get a point
/// and the rest are spaced evenly between them; a closed stroke (last vertex equal to the
/// first) does not repeat its start. A stroke given a single point gets it at its arc-length
/// middle. If all strokes have zero length the points are shared out equally and sit on the
/// vertices. Returns fewer than `n` points only if `strokes` has no vertices at all.
pub fn sample_points(strokes: &[Vec<(f64, f64)>], n: usize) -> Vec<(f64, f64)> {
    let strokes: Vec<Polyline> = strokes
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| Polyline::new(s))
        .collect();
    if strokes.is_empty() || n == 0 {
        return Vec::new();
    }
    let total: f64 = strokes.iter().map(Polyline::length).sum();
    let weights: Vec<f64> = if total > 0.0 {
        strokes.iter().map(Polyline::length).collect()
    } else {
        vec![1.0; strokes.len()]
    };
    let counts = largest_remainder(&weights, n);
    let mut out = Vec::with_capacity(n);
    for (stroke, &count) in strokes.iter().zip(&counts) {
        stroke.sample(count, &mut out);
    }
    out
}

/// [`text_strokes`] followed by [`sample_points`]: exactly `n` target points spelling `text`.
///
/// # Errors
///
/// As [`text_strokes`], and [`FontError::NothingToDraw`] if `text` is empty or only spaces.
pub fn text_points(text: &str, height: f64, n: usize) -> Result<Vec<(f64, f64)>, FontError> {
    let strokes = text_strokes(text, height)?;
    if strokes.is_empty() {
        return Err(FontError::NothingToDraw);
    }
    Ok(sample_points(&strokes, n))
}

/// Total arc length of `strokes`; with [`min_spacing`] this tells how many robots fit on a text.
pub fn total_length(strokes: &[Vec<(f64, f64)>]) -> f64 {
    strokes
        .iter()
        .map(|s| s.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>())
        .sum()
}

/// The smallest distance between any two of `points` (infinite for fewer than two).
///
/// Robots of diameter `d` can stand on the points without touching when this is at least `d`.
pub fn min_spacing(points: &[(f64, f64)]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, &p) in points.iter().enumerate() {
        for &q in &points[i + 1..] {
            best = best.min(dist(p, q));
        }
    }
    best
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    // `sqrt` is correctly rounded everywhere; `hypot` comes from the platform's libm and may not be.
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    (dx * dx + dy * dy).sqrt()
}

fn bounding_box(points: impl Iterator<Item = (f64, f64)>) -> Option<((f64, f64), (f64, f64))> {
    points.fold(None, |acc, p| {
        let ((x0, y0), (x1, y1)) = acc.unwrap_or((p, p));
        Some(((x0.min(p.0), y0.min(p.1)), (x1.max(p.0), y1.max(p.1))))
    })
}

/// Splits `n` into whole shares proportional to `weights` (all finite, not negative, some
/// positive), handing leftover units to the largest fractional parts, ties to the lower index.
fn largest_remainder(weights: &[f64], n: usize) -> Vec<usize> {
    let total: f64 = weights.iter().sum();
    let quotas: Vec<f64> = weights.iter().map(|w| n as f64 * w / total).collect();
    let mut counts: Vec<usize> = quotas.iter().map(|q| q.floor() as usize).collect();
    let mut order: Vec<usize> = (0..weights.len()).collect();
    // Stable sort keeps equal remainders in index order, which makes the tie-break deterministic.
    order.sort_by(|&a, &b| (quotas[b] - quotas[b].floor()).total_cmp(&(quotas[a] - quotas[a].floor())));
    let mut assigned: usize = counts.iter().sum();
    for &i in order.iter().cycle().take(n.saturating_sub(assigned)) {
        counts[i] += 1;
        assigned += 1;
    }
    // Rounding in the quotas can only overshoot by a unit or so; take it back from the smallest remainders.
    for &i in order.iter().rev() {
        if assigned <= n {
            break;
        }
        if counts[i] > 0 {
            counts[i] -= 1;
            assigned -= 1;
        }
    }
    counts
}

/// A stroke prepared for sampling: vertices without repeats, and arc length at each vertex.
struct Polyline {
    verts: Vec<(f64, f64)>,
    cum: Vec<f64>,
}

impl Polyline {
    fn new(points: &[(f64, f64)]) -> Self {
        let mut verts: Vec<(f64, f64)> = Vec::with_capacity(points.len());
        for &p in points {
            // Repeated vertices would make zero-length segments with no direction.
            if verts.last() != Some(&p) {
                verts.push(p);
            }
        }
        let mut cum = Vec::with_capacity(verts.len());
        let mut s = 0.0;
        for (i, &v) in verts.iter().enumerate() {
            if i > 0 {
                s += dist(verts[i - 1], v);
            }
            cum.push(s);
        }
        Self { verts, cum }
    }

    fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    fn is_closed(&self) -> bool {
        self.verts.len() > 2 && dist(self.verts[0], self.verts[self.verts.len() - 1]) <= 1e-12 * self.length()
    }

    /// The point at arc length `t` (clamped to the stroke).
    fn point_at(&self, t: f64) -> (f64, f64) {
        let last = self.verts.len() - 1;
        // First vertex strictly beyond t; the point lies on the segment ending there.
        let j = self.cum.partition_point(|&c| c <= t).clamp(1, last);
        let (a, b) = (self.verts[j - 1], self.verts[j]);
        let seg = self.cum[j] - self.cum[j - 1];
        let u = ((t - self.cum[j - 1]) / seg).clamp(0.0, 1.0);
        (a.0 + (b.0 - a.0) * u, a.1 + (b.1 - a.1) * u)
    }

    /// Indices of vertices where points must land: the start, every sharp corner, and the end.
    fn anchors(&self) -> Vec<usize> {
        let last = self.verts.len() - 1;
        let mut anchors = vec![0];
        for i in 1..last {
            let (p, v, q) = (self.verts[i - 1], self.verts[i], self.verts[i + 1]);
            let (d1, d2) = ((v.0 - p.0, v.1 - p.1), (q.0 - v.0, q.1 - v.1));
            let cos = (d1.0 * d2.0 + d1.1 * d2.1) / (dist(p, v) * dist(v, q));
            if cos < CORNER_COS {
                anchors.push(i);
            }
        }
        anchors.push(last);
        anchors
    }

    /// Appends `count` points spread along this stroke to `out`.
    fn sample(&self, count: usize, out: &mut Vec<(f64, f64)>) {
        let length = self.length();
        if count == 0 {
            return;
        }
        if length == 0.0 {
            out.extend(std::iter::repeat_n(self.verts[0], count));
            return;
        }
        let closed = self.is_closed();
        if count == 1 {
            out.push(if closed {
                self.verts[0]
            } else {
                self.point_at(0.5 * length)
            });
            return;
        }
        // Gaps between consecutive points; a closed stroke also has the gap back to its start.
        let gaps = if closed { count } else { count - 1 };
        let anchors = self.anchors();
        let pieces: Vec<(usize, usize)> = anchors.windows(2).map(|w| (w[0], w[1])).collect();
        if gaps < pieces.len() {
            // Too few points to mark every corner: fall back to plain even spacing.
            for k in 0..count {
                out.push(self.point_at(length * k as f64 / gaps as f64));
            }
            return;
        }
        let piece_gaps = share_gaps(
            &pieces
                .iter()
                .map(|&(a, b)| self.cum[b] - self.cum[a])
                .collect::<Vec<_>>(),
            gaps,
        );
        for (&(a, b), &g) in pieces.iter().zip(&piece_gaps) {
            out.push(self.verts[a]);
            let (start, span) = (self.cum[a], self.cum[b] - self.cum[a]);
            for k in 1..g {
                out.push(self.point_at(start + span * k as f64 / g as f64));
            }
        }
        if !closed {
            out.push(self.verts[self.verts.len() - 1]);
        }
    }
}

/// Splits `gaps` (at least `lengths.len()`) between pieces of the given lengths, at least one each.
///
/// Each further gap goes to the piece whose spacing would stay widest after taking it (ties to
/// the earlier piece), which keeps the closest pair of points as far apart as whole numbers allow:
/// a short piece such as a bevelled apex keeps one wide gap rather than being cut finer than the rest.
fn share_gaps(lengths: &[f64], gaps: usize) -> Vec<usize> {
    let mut shares = vec![1usize; lengths.len()];
    for _ in lengths.len()..gaps {
        let after = |i: usize| lengths[i] / (shares[i] + 1) as f64;
        // Strictly greater keeps the earliest piece on ties.
        let best = (1..lengths.len()).fold(0, |best, i| if after(i) > after(best) { i } else { best });
        shares[best] += 1;
    }
    shares
}

/// The font, in the order [`glyph`] indexes it: `A`-`Z`, `0`-`9`, space.
///
/// Curves are ellipse arcs cut into about 16 segments per half turn, with a vertex at each
/// quadrant point so every visible glyph spans y = 0 to 6 exactly; coordinates are rounded to
/// 1e-4. Sharp apexes (A, M, N, V, W, 4) are bevelled by half a unit, since two arms meeting at a
/// narrow angle would put their sampled points closer together than the spacing along them.
#[rustfmt::skip]
static GLYPHS: [(char, Glyph); 37] = [
    ('A', &[
        &[(0.0, 0.0), (1.75, 6.0), (2.25, 6.0), (4.0, 0.0)],
        &[(1.0, 2.0), (3.0, 2.0)],
    ]),
    ('B', &[
        &[(0.0, 0.0), (0.0, 6.0), (2.2, 6.0), (2.5121, 5.9731), (2.8123, 5.8934), (3.0889, 5.7641), (3.3314, 5.5899),
          (3.5304, 5.3778), (3.6782, 5.1358), (3.7693, 4.8731), (3.8, 4.6), (3.7693, 4.3269), (3.6782, 4.0642),
          (3.5304, 3.8222), (3.3314, 3.6101), (3.0889, 3.4359), (2.8123, 3.3066), (2.5121, 3.2269), (2.2, 3.2),
          (0.4, 3.2)],
        &[(0.4, 2.8), (2.3, 2.8), (2.6317, 2.7731), (2.9506, 2.6934), (3.2445, 2.5641), (3.5021, 2.3899),
          (3.7135, 2.1778), (3.8706, 1.9358), (3.9673, 1.6731), (4.0, 1.4), (3.9673, 1.1269), (3.8706, 0.8642),
          (3.7135, 0.6222), (3.5021, 0.4101), (3.2445, 0.2359), (2.9506, 0.1066), (2.6317, 0.0269), (2.3, 0.0),
          (0.4, 0.0)],
    ]),
    ('C', &[
        &[(3.4142, 5.1213), (3.1111, 5.4944), (2.7654, 5.7716), (2.3902, 5.9424), (2.0, 6.0), (1.6098, 5.9424),
          (1.2346, 5.7716), (0.8889, 5.4944), (0.5858, 5.1213), (0.3371, 4.6667), (0.1522, 4.1481), (0.0384, 3.5853),
          (0.0, 3.0), (0.0384, 2.4147), (0.1522, 1.8519), (0.3371, 1.3333), (0.5858, 0.8787), (0.8889, 0.5056),
          (1.2346, 0.2284), (1.6098, 0.0576), (2.0, 0.0), (2.3902, 0.0576), (2.7654, 0.2284), (3.1111, 0.5056),
          (3.4142, 0.8787)],
    ]),
    ('D', &[
        &[(0.0, 0.0), (0.0, 6.0), (1.5, 6.0), (1.9877, 5.9424), (2.4567, 5.7716), (2.8889, 5.4944), (3.2678, 5.1213),
          (3.5787, 4.6667), (3.8097, 4.1481), (3.952, 3.5853), (4.0, 3.0), (3.952, 2.4147), (3.8097, 1.8519),
          (3.5787, 1.3333), (3.2678, 0.8787), (2.8889, 0.5056), (2.4567, 0.2284), (1.9877, 0.0576), (1.5, 0.0),
          (0.0, 0.0)],
    ]),
    ('E', &[
        &[(4.0, 6.0), (0.0, 6.0), (0.0, 0.0), (4.0, 0.0)],
        &[(0.4, 3.0), (3.0, 3.0)],
    ]),
    ('F', &[
        &[(4.0, 6.0), (0.0, 6.0), (0.0, 0.0)],
        &[(0.4, 3.0), (3.0, 3.0)],
    ]),
    ('G', &[
        &[(3.4142, 5.1213), (3.1111, 5.4944), (2.7654, 5.7716), (2.3902, 5.9424), (2.0, 6.0), (1.6098, 5.9424),
          (1.2346, 5.7716), (0.8889, 5.4944), (0.5858, 5.1213), (0.3371, 4.6667), (0.1522, 4.1481), (0.0384, 3.5853),
          (0.0, 3.0), (0.0384, 2.4147), (0.1522, 1.8519), (0.3371, 1.3333), (0.5858, 0.8787), (0.8889, 0.5056),
          (1.2346, 0.2284), (1.6098, 0.0576), (2.0, 0.0), (2.3902, 0.0576), (2.7654, 0.2284), (3.1111, 0.5056),
          (3.4142, 0.8787), (3.6629, 1.3333), (3.8478, 1.8519), (3.9616, 2.4147), (4.0, 3.0), (2.2, 3.0)],
    ]),
    ('H', &[
        &[(0.0, 0.0), (0.0, 6.0)],
        &[(4.0, 0.0), (4.0, 6.0)],
        &[(0.4, 3.0), (3.6, 3.0)],
    ]),
    ('I', &[
        &[(0.0, 6.0), (4.0, 6.0)],
        &[(2.0, 5.6), (2.0, 0.4)],
        &[(0.0, 0.0), (4.0, 0.0)],
    ]),
    ('J', &[
        &[(4.0, 6.0), (4.0, 2.0), (3.9616, 1.6098), (3.8478, 1.2346), (3.6629, 0.8889), (3.4142, 0.5858),
          (3.1111, 0.3371), (2.7654, 0.1522), (2.3902, 0.0384), (2.0, 0.0), (1.6098, 0.0384), (1.2346, 0.1522),
          (0.8889, 0.3371), (0.5858, 0.5858), (0.3371, 0.8889), (0.1522, 1.2346), (0.0384, 1.6098), (0.0, 2.0)],
    ]),
    ('K', &[
        &[(0.0, 0.0), (0.0, 6.0)],
        &[(4.0, 6.0), (0.5, 3.0), (4.0, 0.0)],
    ]),
    ('L', &[
        &[(0.0, 6.0), (0.0, 0.0), (4.0, 0.0)],
    ]),
    ('M', &[
        &[(0.0, 0.0), (0.0, 6.0), (0.5, 6.0), (1.75, 2.2), (2.25, 2.2), (3.5, 6.0), (4.0, 6.0), (4.0, 0.0)],
    ]),
    ('N', &[
        &[(0.0, 0.0), (0.0, 6.0), (0.5, 6.0), (3.5, 0.0), (4.0, 0.0), (4.0, 6.0)],
    ]),
    ('O', &[
        &[(2.0, 6.0), (1.6098, 5.9424), (1.2346, 5.7716), (0.8889, 5.4944), (0.5858, 5.1213), (0.3371, 4.6667),
          (0.1522, 4.1481), (0.0384, 3.5853), (0.0, 3.0), (0.0384, 2.4147), (0.1522, 1.8519), (0.3371, 1.3333),
          (0.5858, 0.8787), (0.8889, 0.5056), (1.2346, 0.2284), (1.6098, 0.0576), (2.0, 0.0), (2.3902, 0.0576),
          (2.7654, 0.2284), (3.1111, 0.5056), (3.4142, 0.8787), (3.6629, 1.3333), (3.8478, 1.8519), (3.9616, 2.4147),
          (4.0, 3.0), (3.9616, 3.5853), (3.8478, 4.1481), (3.6629, 4.6667), (3.4142, 5.1213), (3.1111, 5.4944),
          (2.7654, 5.7716), (2.3902, 5.9424), (2.0, 6.0)],
    ]),
    ('P', &[
        &[(0.0, 0.0), (0.0, 6.0), (2.2, 6.0), (2.5512, 5.9712), (2.8888, 5.8858), (3.2, 5.7472), (3.4728, 5.5607),
          (3.6966, 5.3334), (3.863, 5.074), (3.9654, 4.7926), (4.0, 4.5), (3.9654, 4.2074), (3.863, 3.926),
          (3.6966, 3.6666), (3.4728, 3.4393), (3.2, 3.2528), (2.8888, 3.1142), (2.5512, 3.0288), (2.2, 3.0),
          (0.4, 3.0)],
    ]),
    ('Q', &[
        &[(3.7321, 1.5), (3.8794, 1.9739), (3.9696, 2.4791), (4.0, 3.0), (3.9616, 3.5853), (3.8478, 4.1481),
          (3.6629, 4.6667), (3.4142, 5.1213), (3.1111, 5.4944), (2.7654, 5.7716), (2.3902, 5.9424), (2.0, 6.0),
          (1.6098, 5.9424), (1.2346, 5.7716), (0.8889, 5.4944), (0.5858, 5.1213), (0.3371, 4.6667), (0.1522, 4.1481),
          (0.0384, 3.5853), (0.0, 3.0), (0.0384, 2.4147), (0.1522, 1.8519), (0.3371, 1.3333), (0.5858, 0.8787),
          (0.8889, 0.5056), (1.2346, 0.2284), (1.6098, 0.0576), (2.0, 0.0), (2.3473, 0.0456), (2.684, 0.1809)],
        &[(2.3, 1.6), (4.0, 0.0)],
    ]),
    ('R', &[
        &[(0.0, 0.0), (0.0, 6.0), (2.3, 6.0), (2.5926, 5.9712), (2.874, 5.8858), (3.1334, 5.7472), (3.3607, 5.5607),
          (3.5472, 5.3334), (3.6858, 5.074), (3.7712, 4.7926), (3.8, 4.5), (3.7712, 4.2074), (3.6858, 3.926),
          (3.5472, 3.6666), (3.3607, 3.4393), (3.1334, 3.2528), (2.874, 3.1142), (2.5926, 3.0288), (2.3, 3.0),
          (4.0, 0.0)],
        &[(0.4, 3.0), (1.9, 3.0)],
    ]),
    ('S', &[
        &[(3.7854, 5.013), (3.6171, 5.2875), (3.382, 5.5294), (3.0898, 5.7287), (2.7526, 5.8773), (2.3842, 5.969),
          (2.0, 6.0), (1.6293, 5.9712), (1.2729, 5.8858), (0.9444, 5.7472), (0.6565, 5.5607), (0.4202, 5.3334),
          (0.2446, 5.074), (0.1365, 4.7926), (0.1, 4.5), (0.1365, 4.2074), (0.2446, 3.926), (0.4202, 3.6666),
          (0.6565, 3.4393), (0.9444, 3.2528), (1.2729, 3.1142), (1.6293, 3.0288), (2.0, 3.0), (2.3902, 2.9712),
          (2.7654, 2.8858), (3.1111, 2.7472), (3.4142, 2.5607), (3.6629, 2.3334), (3.8478, 2.074), (3.9616, 1.7926),
          (4.0, 1.5), (3.9616, 1.2074), (3.8478, 0.926), (3.6629, 0.6666), (3.4142, 0.4393), (3.1111, 0.2528),
          (2.7654, 0.1142), (2.3902, 0.0288), (2.0, 0.0), (1.5956, 0.031), (1.2078, 0.1227), (0.8528, 0.2713),
          (0.5453, 0.4706), (0.2978, 0.7125), (0.1206, 0.987)],
    ]),
    ('T', &[
        &[(0.0, 6.0), (4.0, 6.0)],
        &[(2.0, 5.6), (2.0, 0.0)],
    ]),
    ('U', &[
        &[(0.0, 6.0), (0.0, 2.0), (0.0384, 1.6098), (0.1522, 1.2346), (0.3371, 0.8889), (0.5858, 0.5858),
          (0.8889, 0.3371), (1.2346, 0.1522), (1.6098, 0.0384), (2.0, 0.0), (2.3902, 0.0384), (2.7654, 0.1522),
          (3.1111, 0.3371), (3.4142, 0.5858), (3.6629, 0.8889), (3.8478, 1.2346), (3.9616, 1.6098), (4.0, 2.0),
          (4.0, 6.0)],
    ]),
    ('V', &[
        &[(0.0, 6.0), (1.75, 0.0), (2.25, 0.0), (4.0, 6.0)],
    ]),
    ('W', &[
        &[(0.0, 6.0), (0.75, 0.0), (1.25, 0.0), (1.75, 3.6), (2.25, 3.6), (2.75, 0.0), (3.25, 0.0), (4.0, 6.0)],
    ]),
    ('X', &[
        &[(0.0, 0.0), (4.0, 6.0)],
        &[(0.0, 6.0), (1.7, 3.45)],
        &[(2.3, 2.55), (4.0, 0.0)],
    ]),
    ('Y', &[
        &[(0.0, 6.0), (2.0, 3.0), (4.0, 6.0)],
        &[(2.0, 2.6), (2.0, 0.0)],
    ]),
    ('Z', &[
        &[(0.0, 6.0), (4.0, 6.0), (0.0, 0.0), (4.0, 0.0)],
    ]),
    ('0', &[
        &[(2.0, 6.0), (1.6488, 5.9424), (1.3112, 5.7716), (1.0, 5.4944), (0.7272, 5.1213), (0.5034, 4.6667),
          (0.337, 4.1481), (0.2346, 3.5853), (0.2, 3.0), (0.2346, 2.4147), (0.337, 1.8519), (0.5034, 1.3333),
          (0.7272, 0.8787), (1.0, 0.5056), (1.3112, 0.2284), (1.6488, 0.0576), (2.0, 0.0), (2.3512, 0.0576),
          (2.6888, 0.2284), (3.0, 0.5056), (3.2728, 0.8787), (3.4966, 1.3333), (3.663, 1.8519), (3.7654, 2.4147),
          (3.8, 3.0), (3.7654, 3.5853), (3.663, 4.1481), (3.4966, 4.6667), (3.2728, 5.1213), (3.0, 5.4944),
          (2.6888, 5.7716), (2.3512, 5.9424), (2.0, 6.0)],
        &[(1.3, 1.6), (2.7, 4.4)],
    ]),
    ('1', &[
        &[(0.7, 5.1), (2.0, 6.0), (2.0, 0.4)],
        &[(0.8, 0.0), (3.2, 0.0)],
    ]),
    ('2', &[
        &[(0.2146, 4.8156), (0.3829, 5.145), (0.618, 5.4352), (0.9102, 5.6745), (1.2474, 5.8528), (1.6158, 5.9628),
          (2.0, 6.0), (2.3707, 5.9654), (2.7271, 5.863), (3.0556, 5.6966), (3.3435, 5.4728), (3.5798, 5.2),
          (3.7554, 4.8888), (3.8635, 4.5512), (3.9, 4.2), (3.8711, 3.8874), (3.7854, 3.5844), (3.6454, 3.3),
          (3.4555, 3.043), (0.0, 0.5), (0.0, 0.0), (4.0, 0.0)],
    ]),
    ('3', &[
        &[(0.4593, 5.1917), (0.6218, 5.4196), (0.8334, 5.6183), (1.0866, 5.7807), (1.3723, 5.9011), (1.6805, 5.975),
          (2.0, 6.0), (2.3317, 5.9731), (2.6506, 5.8934), (2.9445, 5.7641), (3.2021, 5.5899), (3.4135, 5.3778),
          (3.5706, 5.1358), (3.6673, 4.8731), (3.7, 4.6), (3.6673, 4.3269), (3.5706, 4.0642), (3.4135, 3.8222),
          (3.2021, 3.6101), (2.9445, 3.4359), (2.6506, 3.3066), (2.3317, 3.2269), (2.0, 3.2), (1.1, 3.2)],
        &[(1.1, 2.8), (2.0, 2.8), (2.3902, 2.7731), (2.7654, 2.6934), (3.1111, 2.5641), (3.4142, 2.3899),
          (3.6629, 2.1778), (3.8478, 1.9358), (3.9616, 1.6731), (4.0, 1.4), (3.9616, 1.1269), (3.8478, 0.8642),
          (3.6629, 0.6222), (3.4142, 0.4101), (3.1111, 0.2359), (2.7654, 0.1066), (2.3902, 0.0269), (2.0, 0.0),
          (1.6241, 0.025), (1.2616, 0.0989), (0.9254, 0.2193), (0.6275, 0.3817), (0.3786, 0.5804), (0.1874, 0.8083)],
    ]),
    ('4', &[
        &[(2.8, 0.0), (2.8, 6.0), (2.3, 6.0), (0.0, 1.8), (2.4, 1.8)],
        &[(3.2, 1.8), (4.0, 1.8)],
    ]),
    ('5', &[
        &[(3.8, 6.0), (0.4679, 6.0), (0.4679, 3.1213), (0.7825, 3.4074), (1.1548, 3.622), (1.5671, 3.755),
          (2.0, 3.8), (2.3902, 3.7635), (2.7654, 3.6554), (3.1111, 3.4798), (3.4142, 3.2435), (3.6629, 2.9556),
          (3.8478, 2.6271), (3.9616, 2.2707), (4.0, 1.9), (3.9616, 1.5293), (3.8478, 1.1729), (3.6629, 0.8444),
          (3.4142, 0.5565), (3.1111, 0.3202), (2.7654, 0.1446), (2.3902, 0.0365), (2.0, 0.0), (1.5842, 0.0415),
          (1.1865, 0.1643), (0.8244, 0.3629), (0.5137, 0.6287), (0.2679, 0.95)],
    ]),
    ('6', &[
        &[(3.2856, 5.2981), (3.0, 5.5981), (2.684, 5.8191), (2.3473, 5.9544), (2.0, 6.0), (1.6098, 5.9424),
          (1.2346, 5.7716), (0.8889, 5.4944), (0.5858, 5.1213), (0.3371, 4.6667), (0.1522, 4.1481), (0.0384, 3.5853),
          (0.0, 3.0), (0.0, 1.9), (0.0384, 1.5293), (0.1522, 1.1729), (0.3371, 0.8444), (0.5858, 0.5565),
          (0.8889, 0.3202), (1.2346, 0.1446), (1.6098, 0.0365), (2.0, 0.0), (2.3902, 0.0365), (2.7654, 0.1446),
          (3.1111, 0.3202), (3.4142, 0.5565), (3.6629, 0.8444), (3.8478, 1.1729), (3.9616, 1.5293), (4.0, 1.9),
          (3.9616, 2.2707), (3.8478, 2.6271), (3.6629, 2.9556), (3.4142, 3.2435), (3.1111, 3.4798), (2.7654, 3.6554),
          (2.3902, 3.7635), (2.0, 3.8), (1.6098, 3.7635), (1.2346, 3.6554), (0.8889, 3.4798), (0.5858, 3.2435)],
    ]),
    ('7', &[
        &[(0.0, 6.0), (4.0, 6.0), (1.4, 0.0)],
    ]),
    ('8', &[
        &[(2.0, 3.4), (2.3121, 3.425), (2.6123, 3.499), (2.8889, 3.6191), (3.1314, 3.7808), (3.3304, 3.9778),
          (3.4782, 4.2025), (3.5693, 4.4464), (3.6, 4.7), (3.5693, 4.9536), (3.4782, 5.1975), (3.3304, 5.4222),
          (3.1314, 5.6192), (2.8889, 5.7809), (2.6123, 5.901), (2.3121, 5.975), (2.0, 6.0), (1.6879, 5.975),
          (1.3877, 5.901), (1.1111, 5.7809), (0.8686, 5.6192), (0.6696, 5.4222), (0.5218, 5.1975), (0.4307, 4.9536),
          (0.4, 4.7), (0.4307, 4.4464), (0.5218, 4.2025), (0.6696, 3.9778), (0.8686, 3.7808), (1.1111, 3.6191),
          (1.3877, 3.499), (1.6879, 3.425), (2.0, 3.4)],
        &[(2.0, 3.0), (1.6098, 2.9712), (1.2346, 2.8858), (0.8889, 2.7472), (0.5858, 2.5607), (0.3371, 2.3334),
          (0.1522, 2.074), (0.0384, 1.7926), (0.0, 1.5), (0.0384, 1.2074), (0.1522, 0.926), (0.3371, 0.6666),
          (0.5858, 0.4393), (0.8889, 0.2528), (1.2346, 0.1142), (1.6098, 0.0288), (2.0, 0.0), (2.3902, 0.0288),
          (2.7654, 0.1142), (3.1111, 0.2528), (3.4142, 0.4393), (3.6629, 0.6666), (3.8478, 0.926), (3.9616, 1.2074),
          (4.0, 1.5), (3.9616, 1.7926), (3.8478, 2.074), (3.6629, 2.3334), (3.4142, 2.5607), (3.1111, 2.7472),
          (2.7654, 2.8858), (2.3902, 2.9712), (2.0, 3.0)],
    ]),
    ('9', &[
        &[(0.7144, 0.7019), (1.0, 0.4019), (1.316, 0.1809), (1.6527, 0.0456), (2.0, 0.0), (2.3902, 0.0576),
          (2.7654, 0.2284), (3.1111, 0.5056), (3.4142, 0.8787), (3.6629, 1.3333), (3.8478, 1.8519), (3.9616, 2.4147),
          (4.0, 3.0), (4.0, 4.1), (3.9616, 4.4707), (3.8478, 4.8271), (3.6629, 5.1556), (3.4142, 5.4435),
          (3.1111, 5.6798), (2.7654, 5.8554), (2.3902, 5.9635), (2.0, 6.0), (1.6098, 5.9635), (1.2346, 5.8554),
          (0.8889, 5.6798), (0.5858, 5.4435), (0.3371, 5.1556), (0.1522, 4.8271), (0.0384, 4.4707), (0.0, 4.1),
          (0.0384, 3.7293), (0.1522, 3.3729), (0.3371, 3.0444), (0.5858, 2.7565), (0.8889, 2.5202), (1.2346, 2.3446),
          (1.6098, 2.2365), (2.0, 2.2), (2.3902, 2.2365), (2.7654, 2.3446), (3.1111, 2.5202), (3.4142, 2.7565)],
    ]),
    (' ', &[]),
];

#[cfg(test)]
mod tests {
    use super::*;

    const SUPPORTED: &str = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 ";

    fn glyph_strokes(c: char) -> Vec<Vec<(f64, f64)>> {
        glyph(c).unwrap().iter().map(|s| s.to_vec()).collect()
    }

    fn distance_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let u = if len2 == 0.0 {
            0.0
        } else {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
        };
        dist(p, (a.0 + dx * u, a.1 + dy * u))
    }

    fn distance_to_strokes(p: (f64, f64), strokes: &[Vec<(f64, f64)>]) -> f64 {
        strokes
            .iter()
            .flat_map(|s| {
                let single = (s.len() == 1).then(|| dist(p, s[0]));
                s.windows(2)
                    .map(move |w| distance_to_segment(p, w[0], w[1]))
                    .chain(single)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn table_is_in_lookup_order_and_lowercase_maps_to_uppercase() {
        assert_eq!(GLYPHS.len(), SUPPORTED.chars().count());
        for (i, c) in SUPPORTED.chars().enumerate() {
            assert_eq!(GLYPHS[i].0, c);
            assert!(std::ptr::eq(glyph(c).unwrap(), GLYPHS[i].1), "{c:?}");
        }
        for c in 'a'..='z' {
            assert!(std::ptr::eq(glyph(c).unwrap(), glyph(c.to_ascii_uppercase()).unwrap()));
        }
        for c in ['?', '-', '.', 'é', '\n'] {
            assert!(glyph(c).is_none(), "{c:?}");
        }
    }

    #[test]
    fn every_glyph_stays_in_its_box_and_has_real_strokes() {
        for c in SUPPORTED.chars() {
            let g = glyph(c).unwrap();
            assert_eq!(g.is_empty(), c == ' ', "{c:?}");
            for stroke in g {
                assert!(stroke.len() >= 2, "{c:?} has a stroke with fewer than two vertices");
                for &(x, y) in *stroke {
                    assert!(
                        (0.0..=GLYPH_WIDTH).contains(&x) && (0.0..=GLYPH_HEIGHT).contains(&y),
                        "{c:?}: ({x}, {y})"
                    );
                }
                assert!(stroke.windows(2).all(|w| w[0] != w[1]), "{c:?} repeats a vertex");
            }
            // Every visible glyph is exactly as tall as the box, so `height` is the height of the ink.
            let ys = || g.iter().flat_map(|s| s.iter().map(|p| p.1));
            if c != ' ' {
                assert_eq!(
                    (ys().fold(f64::MAX, f64::min), ys().fold(f64::MIN, f64::max)),
                    (0.0, GLYPH_HEIGHT),
                    "{c:?}"
                );
            }
        }
    }

    #[test]
    fn text_points_returns_exactly_n_points() {
        for text in ["GRITS", "a", "I", "hello world", "0123456789", "8", " T "] {
            for n in 1..200 {
                assert_eq!(text_points(text, 1.5, n).unwrap().len(), n, "{text:?} n={n}");
            }
            assert!(text_points(text, 1.5, 0).unwrap().is_empty());
        }
    }

    #[test]
    fn text_is_centred_on_the_origin() {
        for text in ["GRITS", "SWARM 42", "Q", "17", "  J"] {
            let strokes = text_strokes(text, 2.0).unwrap();
            let (min, max) = bounding_box(strokes.iter().flatten().copied()).unwrap();
            assert!(
                (min.0 + max.0).abs() < 1e-12 && (min.1 + max.1).abs() < 1e-12,
                "{text:?}"
            );
            assert!((max.1 - min.1 - 2.0).abs() < 1e-12, "{text:?} is not 2 tall");
            let points = text_points(text, 2.0, 150).unwrap();
            let (min, max) = bounding_box(points.iter().copied()).unwrap();
            // Sampled points can miss the very extreme of a curve, by a fraction of a spacing.
            assert!(
                (min.0 + max.0).abs() < 0.05 && (min.1 + max.1).abs() < 0.05,
                "{text:?}: {min:?} {max:?}"
            );
        }
    }

    #[test]
    fn letters_are_one_scaled_unit_apart() {
        let one = text_strokes("I", 3.0).unwrap();
        let two = text_strokes("II", 3.0).unwrap();
        let advance = (GLYPH_WIDTH + LETTER_GAP) * 3.0 / GLYPH_HEIGHT;
        for (a, b) in two[..one.len()].iter().zip(&two[one.len()..]) {
            for (p, q) in a.iter().zip(b) {
                assert!((q.0 - p.0 - advance).abs() < 1e-12 && (q.1 - p.1).abs() < 1e-12);
            }
        }
        // The I serifs span the whole box, so the gap between the two letters' ink is one unit, scaled.
        let right_of_first = two[..one.len()].iter().flatten().map(|p| p.0).fold(f64::MIN, f64::max);
        let left_of_second = two[one.len()..].iter().flatten().map(|p| p.0).fold(f64::MAX, f64::min);
        assert!((left_of_second - right_of_first - LETTER_GAP * 3.0 / GLYPH_HEIGHT).abs() < 1e-12);
    }

    #[test]
    fn output_is_bit_for_bit_deterministic() {
        for n in [1, 7, 60, 199] {
            let a = text_points("GRITS 2025", 0.8, n).unwrap();
            let b = text_points("GRITS 2025", 0.8, n).unwrap();
            let bits = |v: &[(f64, f64)]| v.iter().map(|p| (p.0.to_bits(), p.1.to_bits())).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b));
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let err = text_points("AB?C", 1.0, 10).unwrap_err();
        assert_eq!(err, FontError::UnsupportedChar { ch: '?', index: 2 });
        let message = err.to_string();
        assert!(message.contains("'?'") && message.contains("index 2"), "{message}");
        // Index counts characters, not bytes.
        assert_eq!(
            text_strokes("éA", 1.0).unwrap_err(),
            FontError::UnsupportedChar { ch: 'é', index: 0 }
        );
        assert_eq!(
            text_strokes("Aé", 1.0).unwrap_err(),
            FontError::UnsupportedChar { ch: 'é', index: 1 }
        );
        for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(text_points("A", h, 5), Err(FontError::InvalidHeight(_))),
                "{h}"
            );
        }
        assert_eq!(text_points("", 1.0, 5), Err(FontError::NothingToDraw));
        assert_eq!(text_points("   ", 1.0, 5), Err(FontError::NothingToDraw));
        assert_eq!(text_strokes("   ", 1.0), Ok(Vec::new()));
        let boxed: Box<dyn Error> = Box::new(FontError::NothingToDraw);
        assert!(!boxed.to_string().is_empty());
    }

    #[test]
    fn sampled_points_lie_on_the_strokes() {
        for text in ["GRITS", "BQ8", "MW 0", "k9"] {
            let strokes = text_strokes(text, 6.0).unwrap();
            for n in [1, 2, 3, 5, 17, 60, 199, 500] {
                for p in sample_points(&strokes, n) {
                    let d = distance_to_strokes(p, &strokes);
                    assert!(d < 1e-9, "{text:?} n={n}: {p:?} is {d} off the strokes");
                }
            }
        }
    }

    #[test]
    fn grits_fits_sixty_robots_per_letter_at_six_metres() {
        // Robots of 0.2 m diameter, one letter at a time, 60 robots, 6 m tall letters.
        for c in "GRITS".chars() {
            let strokes = text_strokes(&c.to_string(), 6.0).unwrap();
            let spacing = min_spacing(&sample_points(&strokes, 60));
            // The best any sampler can do: the length shared over the gaps between points.
            let open = strokes.iter().filter(|s| s.first() != s.last()).count();
            let ideal = total_length(&strokes) / (60 - open) as f64;
            if ideal >= 0.25 {
                assert!(spacing >= 0.25, "{c}: {spacing}");
            } else {
                // I and T are too short for 60 points 0.25 m apart; they must still come close to ideal.
                assert!(spacing >= 0.9 * ideal, "{c}: {spacing} vs ideal {ideal}");
            }
        }
    }

    #[test]
    fn every_glyph_samples_close_to_ideal_spacing() {
        for c in SUPPORTED.chars().filter(|&c| c != ' ') {
            let strokes = glyph_strokes(c);
            let length = total_length(&strokes);
            for n in [30, 60, 100] {
                let spacing = min_spacing(&sample_points(&strokes, n));
                let open = strokes.iter().filter(|s| s.first() != s.last()).count();
                let ideal = (length / (n - open) as f64).min(JUNCTION_GAP);
                assert!(spacing >= 0.75 * ideal, "{c} n={n}: {spacing} vs ideal {ideal}");
            }
        }
    }

    #[test]
    fn sampling_covers_ends_and_corners_and_skips_closed_repeats() {
        let line = vec![vec![(0.0, 0.0), (1.0, 0.0)]];
        assert_eq!(sample_points(&line, 3), [(0.0, 0.0), (0.5, 0.0), (1.0, 0.0)]);
        assert_eq!(sample_points(&line, 1), [(0.5, 0.0)]);
        let square = vec![vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]];
        assert_eq!(
            sample_points(&square, 4),
            [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        );
        assert_eq!(sample_points(&square, 8).len(), 8);
        assert!(min_spacing(&sample_points(&square, 8)) > 0.49);
        // An L: the corner gets a point even though even spacing from the start would miss it.
        let ell = vec![vec![(0.0, 1.0), (0.0, 0.0), (2.0, 0.0)]];
        assert!(sample_points(&ell, 5).contains(&(0.0, 0.0)));
        assert!(min_spacing(&sample_points(&ell, 5)) > 0.49);
    }

    #[test]
    fn sampling_handles_degenerate_strokes() {
        assert!(sample_points(&[], 5).is_empty());
        assert!(sample_points(&[vec![]], 5).is_empty());
        assert!(sample_points(&[vec![(1.0, 1.0), (2.0, 2.0)]], 0).is_empty());
        // Only zero-length strokes: shared out equally, points sit on the vertices.
        let dots = vec![vec![(1.0, 2.0)], vec![(3.0, 4.0), (3.0, 4.0)]];
        assert_eq!(sample_points(&dots, 3), [(1.0, 2.0), (1.0, 2.0), (3.0, 4.0)]);
        // A zero-length stroke next to a real one gets nothing; the total is still exact.
        let mixed = vec![vec![(5.0, 5.0)], vec![(0.0, 0.0), (1.0, 0.0)], vec![]];
        let points = sample_points(&mixed, 4);
        assert_eq!(points.len(), 4);
        assert!(points.iter().all(|p| p.1 == 0.0));
        // Fewer points than strokes, and more points than a stroke has corners to mark.
        let many: Vec<Vec<(f64, f64)>> = (0..10).map(|i| vec![(i as f64, 0.0), (i as f64, 1.0)]).collect();
        assert_eq!(sample_points(&many, 3).len(), 3);
        let zigzag = vec![(0..20).map(|i| (i as f64, (i % 2) as f64)).collect::<Vec<_>>()];
        for n in 1..45 {
            assert_eq!(sample_points(&zigzag, n).len(), n);
        }
    }

    #[test]
    fn largest_remainder_is_exact_and_breaks_ties_to_the_earlier_stroke() {
        assert_eq!(largest_remainder(&[1.0, 1.0, 1.0], 2), [1, 1, 0]);
        assert_eq!(largest_remainder(&[1.0, 2.0], 4), [1, 3]);
        let weights = [0.1, 0.7, 3.3, 1e-9, 2.0, 0.0];
        for n in 0..300 {
            assert_eq!(largest_remainder(&weights, n).iter().sum::<usize>(), n);
        }
    }

    #[test]
    fn min_spacing_finds_the_closest_pair() {
        assert_eq!(min_spacing(&[]), f64::INFINITY);
        assert_eq!(min_spacing(&[(1.0, 1.0)]), f64::INFINITY);
        assert_eq!(min_spacing(&[(0.0, 0.0), (3.0, 4.0), (10.0, 0.0), (3.0, 4.5)]), 0.5);
    }

    #[test]
    fn report_grits_lengths() {
        // Not a check: `cargo test -- --nocapture` prints the numbers behind robot counts.
        for c in "GRITS".chars() {
            let strokes = text_strokes(&c.to_string(), 1.0).unwrap();
            let spacing = min_spacing(&sample_points(&text_strokes(&c.to_string(), 6.0).unwrap(), 60));
            println!(
                "{c}: length {:.4} per metre of height, 60 points at 6 m: {spacing:.3} m apart",
                total_length(&strokes)
            );
        }
    }
}
