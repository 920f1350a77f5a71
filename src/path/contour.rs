//! Closed planar curves of straight pieces and circular arcs: the boundaries of
//! virtual walls. A polygon's corners are rounded by arcs tangent to both edges,
//! so that the curve is C1 with piecewise-constant curvature, which the path
//! follower (and the servos) can follow. For Scooter (`N >= 3`) the curve lies at
//! the constant heading `height`.

use super::{Path, PathPoint};
use nalgebra::{SVector, Vector2};
use std::f64::consts::TAU;

#[derive(Clone, Copy, Debug)]
enum Piece {
    /// From `from` along the unit `dir` for `length`.
    Straight {
        from: Vector2<f64>,
        dir: Vector2<f64>,
        length: f64,
    },
    /// Arc about `center` from angle `start` through `sweep` (> 0) radians,
    /// counter-clockwise for `turn = 1`, clockwise for `turn = -1`; `ends` are
    /// the unit radials at its start and end (for the search without
    /// trigonometry).
    Arc {
        center: Vector2<f64>,
        radius: f64,
        start: f64,
        sweep: f64,
        turn: f64,
        ends: [Vector2<f64>; 2],
    },
}

impl Piece {
    fn arc(center: Vector2<f64>, radius: f64, start: f64, sweep: f64, turn: f64) -> Piece {
        let radial = |a: f64| Vector2::new(a.cos(), a.sin());
        Piece::Arc {
            center,
            radius,
            start,
            sweep,
            turn,
            ends: [radial(start), radial(start + turn * sweep)],
        }
    }

    /// The arc of `radius` through `sweep` that starts at `from` along the
    /// unit `incoming` and turns in the sense `turn`: a corner's fillet,
    /// tangent to the edge it leaves.
    fn fillet(
        from: Vector2<f64>,
        incoming: Vector2<f64>,
        radius: f64,
        sweep: f64,
        turn: f64,
    ) -> Piece {
        let side = Vector2::new(-incoming.y, incoming.x) * radius * turn;
        Piece::arc(from + side, radius, (-side.y).atan2(-side.x), sweep, turn)
    }

    fn length(&self) -> f64 {
        match *self {
            Piece::Straight { length, .. } => length,
            Piece::Arc { radius, sweep, .. } => radius * sweep,
        }
    }

    /// Point, tangent and curvature vector at `u` along the piece.
    fn at(&self, u: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        match *self {
            Piece::Straight { from, dir, .. } => (from + dir * u, dir, Vector2::zeros()),
            Piece::Arc {
                center,
                radius,
                start,
                turn,
                ..
            } => {
                let a = start + turn * u / radius;
                let (s, c) = a.sin_cos();
                let radial = Vector2::new(c, s);
                (
                    center + radial * radius,
                    Vector2::new(-s, c) * turn,
                    -radial / radius,
                )
            }
        }
    }

    /// Whether the piece lies farther than `reach` from `r`, told without a
    /// square root: an arc's whole circle does (never a straight piece).
    fn beyond(&self, r: &Vector2<f64>, reach: f64) -> bool {
        match *self {
            Piece::Straight { .. } => false,
            Piece::Arc { center, radius, .. } => {
                let d2 = (r - center).norm_squared();
                d2 > (radius + reach).powi(2) || (radius > reach && d2 < (radius - reach).powi(2))
            }
        }
    }

    /// The piece's point closest to `r`, as `(u, squared distance)`.
    fn closest(&self, r: &Vector2<f64>) -> (f64, f64) {
        let u = match *self {
            Piece::Straight { from, dir, length } => (r - from).dot(&dir).clamp(0.0, length),
            Piece::Arc {
                center,
                radius,
                start,
                sweep,
                turn,
                ..
            } => {
                let d = r - center;
                // Angle past the arc's start in its own sense, in [0, 2 pi); beyond the
                // sweep, the nearer end.
                let a = (turn * (d.y.atan2(d.x) - start)).rem_euclid(TAU);
                let a = if a <= sweep {
                    a
                } else if a - sweep < TAU - a {
                    sweep
                } else {
                    0.0
                };
                a * radius
            }
        };
        (u, (self.at(u).0 - r).norm_squared())
    }

    /// The squared distance from `r` to the piece, without trigonometry: on an
    /// arc, to its circle where `r` lies within its sweep, else to the nearer
    /// end. It is [`Piece::closest`]'s distance to within rounding; the search
    /// ranks pieces by it and takes the winner's point from `closest`.
    fn distance2(&self, r: &Vector2<f64>) -> f64 {
        match *self {
            // A straight piece's own distance, the very bits the full search
            // ranks by (a sharp corner's two edges tie at their vertex).
            Piece::Straight { .. } => self.closest(r).1,
            Piece::Arc {
                center,
                radius,
                sweep,
                turn,
                ends: [first, last],
                ..
            } => {
                let d = r - center;
                // Past the start and short of the end, in the arc's own sense.
                let past = turn * crate::math::cross2(&first, &d) >= 0.0;
                let short = turn * crate::math::cross2(&d, &last) >= 0.0;
                let within = if sweep >= TAU {
                    true
                } else if sweep <= std::f64::consts::PI {
                    past && short
                } else {
                    past || short
                };
                if within {
                    (d.norm() - radius).powi(2)
                } else {
                    let end = |e: Vector2<f64>| (center + e * radius - r).norm_squared();
                    end(first).min(end(last))
                }
            }
        }
    }
}

/// The closest point of a [`Contour`] to a planar point.
#[derive(Clone, Copy, Debug)]
pub struct Nearest {
    /// The point's signed distance to the curve, positive outside, m.
    pub distance: f64,
    /// The closest point's pathlength, and the point.
    pub s: f64,
    pub point: Vector2<f64>,
    /// The outward unit normal and the curvature vector there.
    pub outward: Vector2<f64>,
    pub curvature: Vector2<f64>,
}

/// A closed counter-clockwise curve in the floor plane, parameterised by its
/// pathlength (periodic with period `length`).
#[derive(Clone, Debug)]
pub struct Contour<const N: usize> {
    pieces: Vec<Piece>,
    /// Pathlength at the start of each piece.
    starts: Vec<f64>,
    length: f64,
    /// The third task coordinate along the curve (Scooter's heading), for N >= 3.
    pub height: f64,
    max_curvature: f64,
    /// Whether the curve bounds a convex region (it turns left everywhere).
    convex: bool,
}

/// Why a contour cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum ContourError {
    TooFewVertices,
    /// Edges `edges[0]` and `edges[1]` (edge `i` from vertex `i` to the next)
    /// cross or touch: the polygon crosses or touches itself.
    NotSimple {
        edges: [usize; 2],
    },
    /// The corner radius does not fit on the edges at vertex `index`.
    RadiusTooLarge {
        index: usize,
        largest: f64,
    },
    Degenerate,
}

impl std::fmt::Display for ContourError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ContourError::TooFewVertices => write!(f, "a polygon needs at least 3 vertices"),
            ContourError::NotSimple { edges: [i, j] } => write!(
                f,
                "the polygon crosses or touches itself: edge {i} (from vertex {i}) meets edge {j} (it must be simple)"
            ),
            ContourError::RadiusTooLarge { index, largest } => {
                write!(f, "the corner radius does not fit at vertex {index}: its edges allow at most {largest:.4} m")
            }
            ContourError::Degenerate => write!(
                f,
                "the shape has repeated vertices, collinear corners or a zero size"
            ),
        }
    }
}

impl<const N: usize> Contour<N> {
    fn from_pieces(pieces: Vec<Piece>, height: f64) -> Self {
        let mut starts = Vec::with_capacity(pieces.len());
        let mut length = 0.0;
        let mut max_curvature: f64 = 0.0;
        for p in &pieces {
            starts.push(length);
            length += p.length();
            if let Piece::Arc { radius, .. } = p {
                max_curvature = max_curvature.max(1.0 / radius);
            }
        }
        // Counter-clockwise and simple, the curve is convex where it never turns
        // right: no clockwise arc and no right turn between two straight pieces.
        let convex = (0..pieces.len()).all(|i| match (pieces[i], pieces[(i + 1) % pieces.len()]) {
            (Piece::Arc { turn, .. }, _) => turn > 0.0,
            (Piece::Straight { dir: a, .. }, Piece::Straight { dir: b, .. }) => {
                crate::math::cross2(&a, &b) >= 0.0
            }
            _ => true,
        });
        Contour {
            pieces,
            starts,
            length,
            height,
            max_curvature,
            convex,
        }
    }

    /// Whether the curve bounds a convex region: then the tangent line at the
    /// point nearest any outside point has the whole region on its inner side.
    pub fn convex(&self) -> bool {
        self.convex
    }

    /// A circle about `center`, counter-clockwise from angle 0.
    pub fn circle(center: [f64; 2], radius: f64) -> Result<Self, ContourError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(ContourError::Degenerate);
        }
        Ok(Self::from_pieces(
            vec![Piece::arc(Vector2::from(center), radius, 0.0, TAU, 1.0)],
            0.0,
        ))
    }

    /// A simple polygon (either orientation), every corner rounded by an arc of
    /// `corner_radius` tangent to both edges (0 keeps sharp corners, which only a
    /// stopped cobot can follow).
    pub fn rounded_polygon(
        vertices: &[[f64; 2]],
        corner_radius: f64,
    ) -> Result<Self, ContourError> {
        let n = vertices.len();
        if n < 3 {
            return Err(ContourError::TooFewVertices);
        }
        let mut v: Vec<Vector2<f64>> = vertices.iter().map(|p| Vector2::from(*p)).collect();
        // A repeated vertex first (told as such), then edges that cross or
        // touch, in the order given: a figure of eight has no area, and would
        // be told as a zero size. Touching is told to a billionth of the
        // largest coordinate.
        let size = v
            .iter()
            .map(|p| p.amax())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        if (0..n).any(|i| (v[(i + 1) % n] - v[i]).amax() <= 1e-9 * size) {
            return Err(ContourError::Degenerate);
        }
        for i in 0..n {
            for j in i + 1..n {
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                if !adjacent
                    && segments_meet(&v[i], &v[(i + 1) % n], &v[j], &v[(j + 1) % n], 1e-9 * size)
                {
                    return Err(ContourError::NotSimple { edges: [i, j] });
                }
            }
        }
        let area: f64 = (0..n)
            .map(|i| crate::math::cross2(&v[i], &v[(i + 1) % n]))
            .sum::<f64>()
            / 2.0;
        if !(area.abs() > 1e-12) || !corner_radius.is_finite() || corner_radius < 0.0 {
            return Err(ContourError::Degenerate);
        }
        if area < 0.0 {
            v.reverse();
        }
        // At each corner: the turn angle and the cut, the distance from the vertex to
        // the arc's tangent points on both edges.
        let mut corners = Vec::with_capacity(n);
        for i in 0..n {
            let (prev, here, next) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
            let (a, b) = (here - prev, next - here);
            if a.norm() < 1e-12 || b.norm() < 1e-12 {
                return Err(ContourError::Degenerate);
            }
            let (a, b) = (a.normalize(), b.normalize());
            let turn = crate::math::cross2(&a, &b).atan2(a.dot(&b));
            if turn.abs() < 1e-9 {
                return Err(ContourError::Degenerate);
            }
            corners.push((a, turn, (turn.abs() / 2.0).tan()));
        }
        let mut pieces = Vec::with_capacity(2 * n);
        for i in 0..n {
            let j = (i + 1) % n;
            let edge = v[j] - v[i];
            let len = edge.norm();
            let (cut_i, cut_j) = (corner_radius * corners[i].2, corner_radius * corners[j].2);
            let room = len - cut_i - cut_j;
            if room < -1e-12 {
                return Err(ContourError::RadiusTooLarge {
                    index: i,
                    largest: len / (corners[i].2 + corners[j].2),
                });
            }
            let dir = edge / len;
            if corner_radius > 0.0 {
                // The fillet at vertex i: from edge i-1's end to edge i's start, turning
                // left about a centre on the left (a convex corner) or right.
                let (a, turn, _) = corners[i];
                pieces.push(Piece::fillet(
                    v[i] - a * cut_i,
                    a,
                    corner_radius,
                    turn.abs(),
                    turn.signum(),
                ));
            }
            if room > 0.0 {
                pieces.push(Piece::Straight {
                    from: v[i] + dir * cut_i,
                    dir,
                    length: room,
                });
            }
        }
        Ok(Self::from_pieces(pieces, 0.0))
    }

    /// The radius of the tightest corner that turns in the sense `turn` (1
    /// counter-clockwise, -1 clockwise), a corner [`Contour::eased`] can widen;
    /// `None` without one.
    pub fn tightest(&self, turn: f64) -> Option<f64> {
        self.pieces
            .iter()
            .filter_map(|p| match *p {
                Piece::Arc {
                    radius,
                    turn: t,
                    sweep,
                    ..
                } if t == turn && sweep < TAU => Some(radius),
                _ => None,
            })
            .reduce(f64::min)
    }

    /// The same curve with every corner that turns in the sense `turn` (1
    /// counter-clockwise, -1 clockwise) rounded to at least `radius`, as far as
    /// its straight neighbours have room (two widened corners share an edge in
    /// proportion to what each asks). The wider arc is tangent to the same two
    /// edges, so it cuts the corner on the side it bends toward: seen from
    /// there, a corner a cobot moving at `v` can follow within a sideways
    /// acceleration `a` needs a radius of `v^2 / a` (docs/theory.md, walls).
    pub fn eased(&self, turn: f64, radius: f64) -> Self {
        let n = self.pieces.len();
        let straight = |i: usize| match self.pieces[i % n] {
            Piece::Straight { dir, length, .. } => Some((dir, length)),
            Piece::Arc { .. } => None,
        };
        // What each corner asks of its edges: the tangent points' travel, `(R -
        // r) tan(sweep / 2)`.
        let asks: Vec<f64> = (0..n)
            .map(|i| match self.pieces[i] {
                Piece::Arc {
                    radius: r,
                    sweep,
                    turn: t,
                    ..
                } if t == turn
                    && radius > r
                    && straight(i + n - 1).is_some()
                    && straight(i + 1).is_some() =>
                {
                    (radius - r) * (sweep / 2.0).tan()
                }
                _ => 0.0,
            })
            .collect();
        // What each straight piece grants the corner at its start and at its end.
        let grants: Vec<(f64, f64)> = (0..n)
            .map(|i| match straight(i) {
                Some((_, length)) => {
                    let (a, b) = (asks[(i + n - 1) % n], asks[(i + 1) % n]);
                    let scale = if a + b > length {
                        length / (a + b)
                    } else {
                        1.0
                    };
                    (a * scale, b * scale)
                }
                None => (0.0, 0.0),
            })
            .collect();
        let moved = |i: usize| {
            if asks[i] > 0.0 {
                grants[(i + n - 1) % n].1.min(grants[(i + 1) % n].0)
            } else {
                0.0
            }
        };
        let mut pieces = Vec::with_capacity(n);
        for (i, piece) in self.pieces.iter().enumerate() {
            match *piece {
                Piece::Straight { from, dir, length } => {
                    let (start, end) = (moved((i + n - 1) % n), moved((i + 1) % n));
                    let length = length - start - end;
                    if length > 1e-12 {
                        pieces.push(Piece::Straight {
                            from: from + dir * start,
                            dir,
                            length,
                        });
                    }
                }
                Piece::Arc {
                    radius: r,
                    sweep,
                    turn: t,
                    ..
                } if asks[i] > 0.0 => {
                    let g = moved(i);
                    let tan = (sweep / 2.0).tan();
                    // The curve is C1: the arc starts along its incoming edge.
                    let (start, a, _) = piece.at(0.0);
                    let vertex = start + a * (r * tan);
                    let wide = r + g / tan;
                    pieces.push(Piece::fillet(vertex - a * (wide * tan), a, wide, sweep, t));
                }
                p => pieces.push(p),
            }
        }
        Self::from_pieces(pieces, self.height)
    }

    /// The boundary the reference point of a rigid body follows while every
    /// point of the convex polygon `hull` (offsets from the reference point,
    /// counter-clockwise) stays on the allowed side of this curve: the side
    /// of the outward normal (`outside`, an obstacle) or of the inward one (a
    /// workspace). It is this curve swept by the hull (a Minkowski sum):
    /// each straight piece moved by the offset deepest toward it, each corner
    /// that bends away from the allowed side followed round by one arc per
    /// hull vertex that leads there, joined by the hull's edges (where the body
    /// turns its edge along the corner). A corner that bends round the allowed
    /// side, where two different offsets are deepest toward its two edges,
    /// closes to where the two moved edges cross, rounded there by its own
    /// radius (on the allowed side of both). Placed at `height`. `None` where
    /// that does not close into one smooth curve (a corner between two arcs,
    /// a notch the body does not fit), or for an empty hull.
    pub fn swept(&self, hull: &[Vector2<f64>], outside: bool, height: f64) -> Option<Self> {
        const TOL: f64 = 1e-9;
        if hull.is_empty() {
            return None;
        }
        let sigma = if outside { 1.0 } else { -1.0 };
        let m = hull.len();
        // The hull vertex deepest toward a boundary of allowed normal `nu` (the
        // first of equals).
        let support = |nu: &Vector2<f64>| {
            (0..m).fold(0, |best, k| {
                if hull[k].dot(nu) < hull[best].dot(nu) - TOL {
                    k
                } else {
                    best
                }
            })
        };
        let normal_of = |tangent: &Vector2<f64>| Vector2::new(tangent.y, -tangent.x) * sigma;
        let n = self.pieces.len();
        let mut pieces: Vec<Piece> = Vec::with_capacity(2 * n + 2 * m);
        // Corners to close where the moved edges cross: (index in `pieces` of
        // the straight before, the original arc).
        let mut closes: Vec<(usize, Piece)> = Vec::new();
        for piece in &self.pieces {
            match *piece {
                Piece::Straight { from, dir, length } => {
                    let k = support(&normal_of(&dir));
                    pieces.push(Piece::Straight {
                        from: from - hull[k],
                        dir,
                        length,
                    });
                }
                Piece::Arc {
                    center,
                    radius,
                    start,
                    sweep,
                    turn,
                    ..
                } => {
                    let (_, t0, _) = piece.at(0.0);
                    let (_, t1, _) = piece.at(piece.length());
                    let (first, last) = (support(&normal_of(&t0)), support(&normal_of(&t1)));
                    // The allowed normal is the outward radial where the
                    // curve bends away from the allowed side.
                    let radial0 = Vector2::new(start.cos(), start.sin());
                    let away = normal_of(&t0).dot(&radial0) > 0.0;
                    if !away {
                        if first == last {
                            pieces.push(Piece::arc(
                                center - hull[first],
                                radius,
                                start,
                                sweep,
                                turn,
                            ));
                        } else {
                            closes.push((pieces.len().wrapping_sub(1), *piece));
                        }
                        continue;
                    }
                    // The normal turns with the radial, in the arc's sense; the
                    // deepest vertex moves round the hull the same way.
                    let step = if turn > 0.0 { 1 } else { m - 1 };
                    // Round the corner about vertex `k` through `delta` from
                    // `at`, then along the hull's edge to vertex `j` there.
                    let advance =
                        |pieces: &mut Vec<Piece>, k: usize, j: usize, at: f64, delta: f64| {
                            if delta > 0.0 {
                                pieces.push(Piece::arc(
                                    center - hull[k],
                                    radius,
                                    start + turn * at,
                                    delta,
                                    turn,
                                ));
                            }
                            let a = start + turn * (at + delta);
                            let radial = Vector2::new(a.cos(), a.sin()) * radius;
                            let (from, to) = (center - hull[k] + radial, center - hull[j] + radial);
                            let length = (to - from).norm();
                            if length > TOL {
                                pieces.push(Piece::Straight {
                                    from,
                                    dir: (to - from) / length,
                                    length,
                                });
                            }
                        };
                    let (mut k, mut at) = (first, 0.0);
                    for _ in 0..=m {
                        let j = (k + step) % m;
                        if j == k {
                            break;
                        }
                        // The normal at which `j` becomes as deep as `k`.
                        let edge = if turn > 0.0 {
                            hull[j] - hull[k]
                        } else {
                            hull[k] - hull[j]
                        };
                        let star = Vector2::new(-edge.y, edge.x);
                        let mut delta =
                            (turn * (star.y.atan2(star.x) - (start + turn * at))).rem_euclid(TAU);
                        if delta > TAU - TOL {
                            delta = 0.0;
                        }
                        let left = sweep - at;
                        if delta > left + TOL || (delta > left - TOL && k == last) {
                            break;
                        }
                        let delta = delta.min(left);
                        advance(&mut pieces, k, j, at, delta);
                        at += delta;
                        k = j;
                    }
                    // The walk ends on a vertex as deep as the next piece's
                    // (a hull edge parallel to it within the tolerances):
                    // the edge between them joins the two.
                    if k != last {
                        if (hull[k] - hull[last]).dot(&normal_of(&t1)).abs() > TOL {
                            return None;
                        }
                        advance(&mut pieces, k, last, at, sweep - at);
                        at = sweep;
                        k = last;
                    }
                    if sweep - at > 0.0 {
                        pieces.push(Piece::arc(
                            center - hull[k],
                            radius,
                            start + turn * at,
                            sweep - at,
                            turn,
                        ));
                    }
                }
            }
        }
        // Every piece a corner to close (a room rounded into a circle): no
        // straight is left to close them on.
        if pieces.is_empty() {
            return None;
        }
        // Close the corners: the straight before and the one after moved to
        // where they cross, less the corner's own cut.
        for (before, corner) in closes.iter().rev() {
            let Piece::Arc {
                radius,
                sweep,
                turn,
                ..
            } = *corner
            else {
                return None;
            };
            let after = (before.wrapping_add(1)) % pieces.len();
            let before = if *before == usize::MAX {
                pieces.len() - 1
            } else {
                *before
            };
            let (
                Piece::Straight {
                    from: pa, dir: a, ..
                },
                Piece::Straight {
                    from: pb,
                    dir: b,
                    length: lb,
                },
            ) = (pieces[before], pieces[after])
            else {
                return None;
            };
            // pa + a u = pb + b w.
            let det = crate::math::cross2(&a, &b);
            if det.abs() < TOL {
                return None;
            }
            let d = pb - pa;
            let u = crate::math::cross2(&d, &b) / det;
            let w = crate::math::cross2(&d, &a) / det;
            let cut = radius * (sweep / 2.0).tan();
            let (la2, lb2) = (u - cut, lb - (w + cut));
            if !(la2 > TOL && lb2 > TOL) {
                return None;
            }
            let cross = pa + a * u;
            let start = cross - a * cut;
            pieces[before] = Piece::Straight {
                from: pa,
                dir: a,
                length: la2,
            };
            pieces[after] = Piece::Straight {
                from: cross + b * cut,
                dir: b,
                length: lb2,
            };
            pieces.insert(before + 1, Piece::fillet(start, a, radius, sweep, turn));
        }
        let swept = Self::from_pieces(pieces, height);
        // One smooth closed curve, or none.
        let k = swept.pieces.len();
        for i in 0..k {
            let (p, t, _) = swept.pieces[i].at(swept.pieces[i].length());
            let (q, u, _) = swept.pieces[(i + 1) % k].at(0.0);
            if (p - q).norm() > 1e-7 || (t - u).norm() > 1e-6 {
                return None;
            }
        }
        swept.simple().then_some(swept)
    }

    /// Whether the curve does not cross itself, told on a polygon through its
    /// pieces' ends and points along its arcs every 7.5 degrees (moved
    /// edges that are not neighbours, a corridor the body does not fit).
    fn simple(&self) -> bool {
        let mut points: Vec<Vector2<f64>> = Vec::new();
        for p in &self.pieces {
            let steps = match *p {
                Piece::Straight { .. } => 1,
                Piece::Arc { sweep, .. } => (sweep / (TAU / 48.0)).ceil().max(1.0) as usize,
            };
            for j in 0..steps {
                points.push(p.at(p.length() * j as f64 / steps as f64).0);
            }
        }
        let n = points.len();
        (0..n).all(|i| {
            (i + 2..n).all(|j| {
                (i == 0 && j == n - 1)
                    || !segments_cross(
                        &points[i],
                        &points[(i + 1) % n],
                        &points[j],
                        &points[(j + 1) % n],
                    )
            })
        })
    }

    /// The same curve moved by `offset` in the plane and placed at `height`.
    pub fn moved(&self, offset: [f64; 2], height: f64) -> Self {
        let d = Vector2::from(offset);
        let pieces = self
            .pieces
            .iter()
            .map(|p| {
                let mut p = *p;
                match &mut p {
                    Piece::Straight { from, .. } => *from += d,
                    Piece::Arc { center, .. } => *center += d,
                }
                p
            })
            .collect();
        Self::from_pieces(pieces, height)
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    fn locate(&self, s: f64) -> (usize, f64) {
        // `rem_euclid` leaves a pathlength within one turn as it is.
        let s = if (0.0..self.length).contains(&s) {
            s
        } else {
            s.rem_euclid(self.length)
        };
        let i = self.starts.partition_point(|&a| a <= s).saturating_sub(1);
        (i, (s - self.starts[i]).min(self.pieces[i].length()))
    }

    /// Planar point, unit tangent and curvature vector at pathlength `s`.
    pub fn planar(&self, s: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let (i, u) = self.locate(s);
        self.pieces[i].at(u)
    }

    /// Signed distance of the planar point `r` (positive outside), the pathlength of
    /// the closest point, and the outward unit normal there.
    pub fn signed_distance(&self, r: &Vector2<f64>) -> (f64, f64, Vector2<f64>) {
        let (d, s, outward, _) = self.signed_distance_curving(r);
        (d, s, outward)
    }

    /// The same, with the curvature vector at the closest point.
    pub fn signed_distance_curving(
        &self,
        r: &Vector2<f64>,
    ) -> (f64, f64, Vector2<f64>, Vector2<f64>) {
        let n = self.nearest(r);
        (n.distance, n.s, n.outward, n.curvature)
    }

    /// The closest point of the curve to the planar point `r`, with `r`'s
    /// signed distance (positive outside).
    pub fn nearest(&self, r: &Vector2<f64>) -> Nearest {
        // The nearest piece (the first of equals), ranked without trigonometry:
        // the straight pieces first, so that the arcs' circle bounds start from a
        // near distance and skip the arcs that cannot be nearer. The bound is
        // widened by a nanometre, far past its rounding.
        let mut best = (f64::INFINITY, 0);
        let rank = |best: &mut (f64, usize), i: usize, d2: f64| {
            if d2 < best.0 || (d2 == best.0 && i < best.1) {
                *best = (d2, i);
            }
        };
        for (i, p) in self.pieces.iter().enumerate() {
            if matches!(p, Piece::Straight { .. }) {
                rank(&mut best, i, p.distance2(r));
            }
        }
        let mut reach = best.0.sqrt() + 1e-9;
        for (i, p) in self.pieces.iter().enumerate() {
            if matches!(p, Piece::Arc { .. }) && !p.beyond(r, reach) {
                let d2 = p.distance2(r);
                if d2 < best.0 {
                    reach = d2.sqrt() + 1e-9;
                }
                rank(&mut best, i, d2);
            }
        }
        // Nothing ranked (a point that is not finite): the search's start, at
        // infinity from the curve's start, as a full search leaves it.
        let best = if best.0 < f64::INFINITY {
            let (u, d2) = self.pieces[best.1].closest(r);
            (d2, self.starts[best.1] + u)
        } else {
            (f64::INFINITY, 0.0)
        };
        let (q, t, k) = self.planar(best.1);
        // For a counter-clockwise C1 curve the outward normal is the tangent turned right.
        let outward = Vector2::new(t.y, -t.x);
        let d = best.0.sqrt();
        let sign = if (r - q).dot(&outward) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        Nearest {
            distance: sign * d,
            s: best.1,
            point: q,
            outward,
            curvature: k,
        }
    }

    /// Points along the curve for drawing, spacing at most `step`.
    pub fn outline(&self, step: f64) -> Vec<[f64; 2]> {
        let n = ((self.length / step.max(1e-6)).ceil() as usize).clamp(8, 100_000);
        (0..=n)
            .map(|k| self.planar(self.length * k as f64 / n as f64).0.into())
            .collect()
    }
}

fn segments_cross(a: &Vector2<f64>, b: &Vector2<f64>, c: &Vector2<f64>, d: &Vector2<f64>) -> bool {
    let o = |p: &Vector2<f64>, q: &Vector2<f64>, r: &Vector2<f64>| {
        crate::math::cross2(&(q - p), &(r - p))
    };
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Whether segments `ab` and `cd` cross, or come within `eps` of each other
/// (an end on the other segment, a shared point, an overlap).
fn segments_meet(
    a: &Vector2<f64>,
    b: &Vector2<f64>,
    c: &Vector2<f64>,
    d: &Vector2<f64>,
    eps: f64,
) -> bool {
    let to_segment = |p: &Vector2<f64>, from: &Vector2<f64>, to: &Vector2<f64>| {
        let e = to - from;
        let t = if e.norm_squared() > 0.0 {
            ((p - from).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (from + e * t)).norm()
    };
    segments_cross(a, b, c, d)
        || to_segment(a, c, d) <= eps
        || to_segment(b, c, d) <= eps
        || to_segment(c, a, b) <= eps
        || to_segment(d, a, b) <= eps
}

impl<const N: usize> Path<N> for Contour<N> {
    fn eval(&self, s: f64) -> PathPoint<N> {
        let (p, t, k) = self.planar(s);
        let mut point = SVector::<f64, N>::zeros();
        let mut tangent = SVector::<f64, N>::zeros();
        let mut curvature = SVector::<f64, N>::zeros();
        point[0] = p.x;
        point[1] = p.y;
        tangent[0] = t.x;
        tangent[1] = t.y;
        curvature[0] = k.x;
        curvature[1] = k.y;
        if N >= 3 {
            point[2] = self.height;
        }
        PathPoint {
            point,
            tangent,
            curvature,
        }
    }

    fn span(&self) -> Option<(f64, f64)> {
        None
    }

    fn period(&self) -> Option<f64> {
        Some(self.length())
    }

    /// The global closest point, unwrapped to the turn nearest the hint (so that a
    /// tracker's pathlength grows continuously around the loop).
    fn closest(&self, r: &SVector<f64, N>, hint: Option<f64>) -> f64 {
        let (_, s, _) = self.signed_distance(&Vector2::new(r[0], r[1]));
        match hint {
            Some(h) if h.is_finite() => s + ((h - s) / self.length).round() * self.length,
            _ => s,
        }
    }

    fn max_curvature(&self) -> f64 {
        self.max_curvature
    }

    fn polyline(&self, step: f64, _default_span: (f64, f64)) -> Vec<SVector<f64, N>> {
        let n = ((self.length / step.max(1e-6)).ceil() as usize).clamp(8, 100_000);
        (0..=n)
            .map(|k| self.eval(self.length * k as f64 / n as f64).point)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::testing::check_differential;

    /// An L shape: one reflex corner, rounded by a clockwise arc.
    fn l_shape<const N: usize>() -> Contour<N> {
        Contour::rounded_polygon(
            &[
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [1.0, 1.0],
                [1.0, 2.0],
                [0.0, 2.0],
            ],
            0.2,
        )
        .unwrap()
    }

    /// Widening the L's reflex corner from 0.2 to 0.5 m: the same curve as the L
    /// rounded by 0.5 at that corner (its arc tangent to the same edges, so the
    /// length falls by (2 tan 45 deg - pi / 2)(0.5 - 0.2)), C1, outside the
    /// original everywhere, with its convex corners as they were; asked past its
    /// edges' room, the corner takes all of the shorter edge and no more.
    #[test]
    fn eased_corners_are_tangent_to_the_same_edges() {
        let l = l_shape::<2>();
        assert_eq!((l.tightest(-1.0), l.tightest(1.0)), (Some(0.2), Some(0.2)));
        assert_eq!(
            Contour::<2>::circle([0.0, 0.0], 1.0).unwrap().tightest(1.0),
            None
        );
        let e = l.eased(-1.0, 0.5);
        let shorter = (2.0 - std::f64::consts::FRAC_PI_2) * 0.3;
        assert!((l.length() - e.length() - shorter).abs() < 1e-12);
        assert_eq!(reflex_radii(&e), [0.5]);
        for k in 0..400 {
            let s = e.length() * (k as f64 + 0.5) / 400.0;
            if !e.starts.iter().any(|&a| (s - a).abs() < 2e-4) {
                check_differential(&e, s, 1e-6);
            }
            let (q, _, _) = e.planar(s);
            assert!(l.signed_distance(&q).0 > -1e-12, "{q:?} inside the L");
        }
        // The wide arc's middle: 0.5 (sqrt 2 - 1) from the vertex (1, 1) along
        // the diagonal into the outside.
        let mid =
            Vector2::new(1.0, 1.0) + Vector2::new(1.0, 1.0).normalize() * 0.5 * (2f64.sqrt() - 1.0);
        assert!(e.signed_distance(&mid).0.abs() < 1e-12);
        // The convex corners keep their 0.2 m: the unchanged counter-clockwise turn.
        assert_eq!(l.eased(1.0, 0.2).length().to_bits(), l.length().to_bits());
        // The reflex corner's edges are 0.6 m long between their fillets: a
        // radius of 5 m asks 4.8 m of each and gets 0.6, a radius of 0.8 m,
        // and the two edges are gone.
        let wide = l.eased(-1.0, 5.0);
        assert_eq!(reflex_radii(&wide), [0.8]);
        assert_eq!(wide.pieces.len(), l.pieces.len() - 2);
    }

    /// The radii of the clockwise arcs, to a nanometre.
    fn reflex_radii<const N: usize>(c: &Contour<N>) -> Vec<f64> {
        c.pieces
            .iter()
            .filter_map(|p| match *p {
                Piece::Arc { radius, turn, .. } if turn < 0.0 => Some((radius * 1e9).round() / 1e9),
                _ => None,
            })
            .collect()
    }

    /// A body's swept boundary: where its reference point may be for every
    /// point of its hull to be allowed. Held point by point at 20 000 places
    /// round an obstacle's L (a reflex corner the moved edges close), a box,
    /// and a room (a workspace, whose corners close), for a triangle at two
    /// headings and a single point: where the swept curve allows the reference
    /// point, every point of the hull (its vertices and points along its
    /// edges) is allowed; conversely a body clear by more than 3 cm (what a
    /// closed corner's rounding may give away) is allowed, and round the box
    /// (no corner to close) one clear by a micrometre. A corridor the body
    /// does not fit has no swept curve.
    #[test]
    fn a_swept_boundary_keeps_every_point_of_the_body_allowed() {
        let triangle = [[0.3, 0.0], [-0.2, 0.25], [-0.2, -0.25]];
        let l = Contour::<3>::rounded_polygon(
            &[
                [0.0, 0.0],
                [3.0, 0.0],
                [3.0, 1.0],
                [1.0, 1.0],
                [1.0, 3.0],
                [0.0, 3.0],
            ],
            0.05,
        )
        .unwrap();
        let square =
            Contour::<3>::rounded_polygon(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], 0.05)
                .unwrap();
        let room = Contour::<3>::rounded_polygon(
            &[[-2.0, -2.0], [4.0, -2.0], [4.0, 3.0], [-2.0, 3.0]],
            0.05,
        )
        .unwrap();
        let mut rng = crate::rng::SplitMix::new(5);
        for (shape, outside, exact) in [
            (&l, true, false),
            (&square, true, true),
            (&room, false, false),
        ] {
            for heading in [0.0, 0.7] {
                let (s, c) = f64::sin_cos(heading);
                let hull: Vec<Vector2<f64>> = triangle
                    .iter()
                    .map(|p| Vector2::new(c * p[0] - s * p[1], s * p[0] + c * p[1]))
                    .collect();
                let swept = shape.swept(&hull, outside, heading).expect("the body fits");
                let sign = if outside { 1.0 } else { -1.0 };
                let allowed = |c: &Contour<3>, p: &Vector2<f64>| sign * c.signed_distance(p).0;
                let mut body = hull.clone();
                for k in 0..3 {
                    for i in 1..10 {
                        body.push(hull[k] + (hull[(k + 1) % 3] - hull[k]) * (i as f64 / 10.0));
                    }
                }
                let (mut inside, mut outside_count) = (0, 0);
                for _ in 0..3_000 {
                    let q = Vector2::new(-2.5 + 7.0 * rng.unit(), -2.5 + 6.0 * rng.unit());
                    let worst = body
                        .iter()
                        .map(|h| allowed(shape, &(q + h)))
                        .fold(f64::INFINITY, f64::min);
                    let d = allowed(&swept, &q);
                    if d > 1e-9 {
                        assert!(
                            worst > -1e-9,
                            "{q:?} at {heading}: a body point {worst} inside"
                        );
                        outside_count += 1;
                    } else {
                        inside += 1;
                    }
                    // Clear of the body by more than the closed corners'
                    // rounding gives away (exactly, round the box).
                    let margin = if exact { 1e-6 } else { 0.03 };
                    if worst > margin {
                        assert!(d > 0.0, "{q:?} at {heading}: the body is clear by {worst}, the swept curve says {d}");
                    }
                }
                assert!(
                    inside > 100 && outside_count > 100,
                    "{inside} {outside_count}"
                );
            }
        }
        // A corridor 0.3 m wide between two rooms: the triangle (0.5 m
        // across) does not fit, and its moved walls cross away from any
        // corner: no swept curve.
        let dumbbell = Contour::<3>::rounded_polygon(
            &[
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 0.85],
                [3.0, 0.85],
                [3.0, 0.0],
                [5.0, 0.0],
                [5.0, 2.0],
                [3.0, 2.0],
                [3.0, 1.15],
                [2.0, 1.15],
                [2.0, 2.0],
                [0.0, 2.0],
            ],
            0.05,
        )
        .unwrap();
        let hull: Vec<Vector2<f64>> = triangle.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        assert!(dumbbell.swept(&hull, false, 0.0).is_none());
        // A square room rounded into a circle (its straights shorter than
        // the tolerance) under a four-point body: no piece but corners to
        // close, and no swept curve, either side.
        let circle = Contour::<3>::rounded_polygon(
            &[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
            1.0000000000004,
        )
        .unwrap();
        let body: Vec<Vector2<f64>> = [[0.2, 0.15], [-0.2, 0.15], [-0.2, -0.15], [0.2, -0.15]]
            .iter()
            .map(|p| Vector2::new(p[0], p[1]))
            .collect();
        // Inside it (a room): every piece a corner to close, no swept curve.
        assert!(circle.swept(&body, false, 0.0).is_none());
        // Round it (an obstacle): its arcs moved out by the body, one each.
        let round = circle
            .swept(&body, true, 0.0)
            .expect("a curve round the circle");
        assert!(round.pieces.len() >= circle.pieces.len());
        // One point: the curve moved by it.
        let point = [Vector2::new(0.2, -0.1)];
        let one = l.swept(&point, true, 0.0).unwrap();
        assert!((one.length() - l.length()).abs() < 1e-12);
        let q = Vector2::new(1.5, 1.5);
        let moved = l.moved([-0.2, 0.1], 0.0);
        assert!((one.signed_distance(&q).0 - moved.signed_distance(&q).0).abs() < 1e-12);
    }

    fn rounded_square() -> Contour<3> {
        // Clockwise on purpose: the constructor orients it.
        Contour::rounded_polygon(&[[0.0, 0.0], [0.0, 1.0], [2.0, 1.0], [2.0, 0.0]], 0.1)
            .unwrap()
            .moved([0.0, 0.0], 0.3)
    }

    /// Ranking the pieces without trigonometry and skipping the arcs that
    /// cannot be nearer finds, to the bit, the piece and point a search of
    /// every piece with its arctangent finds: near the contour, on it, far from
    /// it, inside and out, on convex and reflex corners (arcs of either sense,
    /// a narrow tip's sweep near 3 rad), a circle, sharp corners, and at a
    /// point that is not a number.
    #[test]
    fn the_bounded_search_is_the_full_search() {
        let shapes = [
            rounded_square(),
            l_shape(),
            Contour::rounded_polygon(&[[0.0, 0.0], [3.0, 0.2], [0.0, 0.4]], 0.05).unwrap(),
            Contour::circle([0.5, -0.5], 0.7).unwrap(),
            // Sharp corners: two edges tie at each vertex.
            Contour::rounded_polygon(&[[0.0, 0.0], [3.0, 0.2], [1.0, 1.5], [0.0, 0.4]], 0.0)
                .unwrap(),
        ];
        for c in &shapes {
            bounded_search_is_full_search(c);
        }
    }

    fn bounded_search_is_full_search(c: &Contour<3>) {
        let full = |r: &Vector2<f64>| {
            let mut best = (f64::INFINITY, 0.0);
            for (i, p) in c.pieces.iter().enumerate() {
                let (u, d2) = p.closest(r);
                if d2 < best.0 {
                    best = (d2, c.starts[i] + u);
                }
            }
            best
        };
        let mut rng = crate::rng::SplitMix::new(7);
        for k in 0..20_000 {
            let spread = [0.05, 0.5, 5.0][k % 3];
            let s = rng.unit() * c.length();
            let (q, t, _) = c.planar(s);
            let r = q
                + Vector2::new(t.y, -t.x) * spread * (2.0 * rng.unit() - 1.0)
                + t * 1e-3 * rng.normal();
            let (d, at, _, _) = c.signed_distance_curving(&r);
            let (d2, want) = full(&r);
            assert_eq!(at.to_bits(), want.to_bits(), "{r:?}");
            assert_eq!(d.abs().to_bits(), d2.sqrt().to_bits(), "{r:?}");
        }
        let nan = Vector2::new(f64::NAN, 0.5);
        let (d, at, _, _) = c.signed_distance_curving(&nan);
        let (d2, want) = full(&nan);
        assert!(
            at.to_bits() == want.to_bits() && d.abs() == d2.sqrt(),
            "{d} {at}"
        );
    }

    #[test]
    fn rounded_polygon_is_arclength_parameterised_and_c1() {
        let c = rounded_square();
        let expected = 2.0 * (2.0 - 0.2) + 2.0 * (1.0 - 0.2) + TAU * 0.1;
        assert!(
            (c.length() - expected).abs() < 1e-12,
            "length {} vs {expected}",
            c.length()
        );
        // Away from the joints (where the curvature jumps) tangent and curvature match
        // central differences; at the joints the tangent is continuous.
        for k in 0..200 {
            let s = c.length() * (k as f64 + 0.37) / 200.0;
            let near_joint = c
                .starts
                .iter()
                .chain([c.length()].iter())
                .any(|&a| (s - a).abs() < 2e-4);
            if !near_joint {
                check_differential(&c, s, 1e-6);
            }
        }
        for &a in &c.starts {
            let (before, after) = (c.eval(a - 1e-9).tangent, c.eval(a + 1e-9).tangent);
            assert!((before - after).norm() < 1e-6, "tangent jumps at s = {a}");
            assert!((c.eval(a - 1e-9).point - c.eval(a + 1e-9).point).norm() < 1e-8);
        }
        assert_eq!(c.eval(1.0).point[2], 0.3);
        assert!((c.max_curvature() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn signed_distance_is_exact_on_edges_and_corners() {
        let c = rounded_square();
        let sd = |x: f64, y: f64| c.signed_distance(&Vector2::new(x, y)).0;
        assert!((sd(1.0, 1.2) - 0.2).abs() < 1e-12);
        assert!((sd(1.0, 0.9) + 0.1).abs() < 1e-12);
        assert!((sd(-0.3, 0.5) - 0.3).abs() < 1e-12);
        // Off a rounded corner: distance to the fillet circle about (1.9, 0.9).
        let d = (0.3f64 * 0.3 * 2.0).sqrt() - 0.1;
        assert!((sd(2.2, 1.2) - d).abs() < 1e-12);
        let (_, s, n) = c.signed_distance(&Vector2::new(1.0, 1.2));
        assert!((n - Vector2::new(0.0, 1.0)).norm() < 1e-12);
        assert!((c.planar(s).0 - Vector2::new(1.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn concave_corners_round_outward_and_circles_close() {
        let l = l_shape::<2>();
        for k in 0..300 {
            let s = l.length() * (k as f64 + 0.5) / 300.0;
            if !l.starts.iter().any(|&a| (s - a).abs() < 2e-4) {
                check_differential(&l, s, 1e-6);
            }
        }
        // The reflex corner's fillet bulges into the shape's outside: (1.1, 1.1) lies
        // outside the rounded L by 0.2 (sqrt 2 - 1) - 0.1 sqrt 2 ... check its sign only.
        assert!(l.signed_distance(&Vector2::new(1.05, 1.05)).0 < 0.0);
        assert!(l.signed_distance(&Vector2::new(1.5, 1.5)).0 > 0.0);
        let c = Contour::<2>::circle([1.0, -1.0], 0.5).unwrap();
        check_differential(&c, 0.3, 1e-7);
        assert!((c.signed_distance(&Vector2::new(1.0, 0.0)).0 - 0.5).abs() < 1e-12);
        let s = c.closest(&SVector::<f64, 2>::new(1.0, 0.0), Some(10.0));
        assert!(
            (s - (TAU * 0.5 * 0.25 + TAU * 0.5 * 3.0)).abs() < 1e-9,
            "unwrapped closest {s}"
        );
    }

    #[test]
    fn bad_polygons_are_refused() {
        assert_eq!(
            Contour::<2>::rounded_polygon(&[[0.0, 0.0], [1.0, 0.0]], 0.0).unwrap_err(),
            ContourError::TooFewVertices
        );
        assert_eq!(
            Contour::<2>::rounded_polygon(&[[0.0, 0.0], [2.0, 1.0], [2.0, 0.0], [0.0, 1.5]], 0.0)
                .unwrap_err(),
            ContourError::NotSimple { edges: [0, 2] }
        );
        // A bow tie that touches itself at a vertex, and a side folded back
        // onto another.
        assert_eq!(
            Contour::<2>::rounded_polygon(
                &[
                    [0.0, 0.5],
                    [1.0, 1.0],
                    [2.0, 0.5],
                    [2.0, 1.5],
                    [1.0, 1.0],
                    [0.0, 1.5]
                ],
                0.0
            )
            .unwrap_err(),
            ContourError::NotSimple { edges: [0, 3] }
        );
        assert_eq!(
            Contour::<2>::rounded_polygon(&[[0.0, 1.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0]], 0.0)
                .unwrap_err(),
            ContourError::NotSimple { edges: [0, 2] }
        );
        // A figure of eight, whose area is zero, is told by its crossing.
        assert_eq!(
            Contour::<2>::rounded_polygon(&[[1.0, -1.0], [2.0, 1.0], [2.0, -1.0], [1.0, 1.0]], 0.0)
                .unwrap_err(),
            ContourError::NotSimple { edges: [0, 2] }
        );
        assert!(matches!(
            Contour::<2>::rounded_polygon(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.8),
            Err(ContourError::RadiusTooLarge { .. })
        ));
    }
}
