//! From the `[fixtures]` table to a fixture set, checking every field.

use super::check::{path, Check};
use super::schema::{
    FixturesSpec, ForbidSpec, ObstacleShapeSpec, ObstacleSpec, ShapeSpec, WorldFile,
};
use crate::cobot::Architecture;
use crate::control::fixtures::{FixtureSet, Forbid, FreeMode, Guide, Wall, WallLaw};
use crate::control::Gains;
use crate::path::{Contour, ContourError};
use nalgebra::SVector;

/// The world's switches of the fixture set, `(at, on)` in time order.
pub(super) fn switches(c: &mut Check, fx: &FixturesSpec) -> Vec<(f64, bool)> {
    let mut out: Vec<(f64, bool)> = Vec::with_capacity(fx.switches.len());
    for (i, sw) in fx.switches.iter().enumerate() {
        let key = format!("fixtures.switches.{i}.at");
        if !c.non_negative(&key, "a time in seconds", sw.at) {
            continue;
        }
        if let Some(&(last, _)) = out.last() {
            if sw.at < last {
                c.err(
                    &key,
                    format!("switches go in time order ({} is before {last})", sw.at),
                );
                continue;
            }
        }
        out.push((sw.at, sw.on));
    }
    out
}

/// The most a guarded outline's points are apart, m: a wall's rounded corner
/// (radius `r`, the margin round an obstacle's corner) pokes at most
/// `r - sqrt(r^2 - d^2 / 4)` between two of them, 6.7 mm at 5 cm apart round
/// a 5 cm margin.
const OUTLINE_SPACING: f64 = 0.05;

/// An outline's corners and points along its edges at most
/// [`OUTLINE_SPACING`] apart: what a wall guarding the outline guards, so that
/// an edge between two corners cannot slide onto a corner of the wall.
fn guarded_outline(corners: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut points = Vec::new();
    for (i, a) in corners.iter().enumerate() {
        let b = corners[(i + 1) % corners.len()];
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (length / OUTLINE_SPACING).ceil().max(1.0) as usize;
        for j in 0..n {
            let t = j as f64 / n as f64;
            points.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    points
}

/// The fixture set a world asks for, starting in free mode along `direction`.
/// `mass` is the plant's, the default of free mode's apparent mass; the apparent
/// rotational inertia defaults to the plant's own, taken when the run starts.
pub(super) fn fixture_set<A: Architecture<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    fx: &FixturesSpec,
    model: &A,
    config: &SVector<f64, N>,
    direction: SVector<f64, N>,
    mass: f64,
) -> Option<FixtureSet<A, N, C>> {
    let mut ok = c.positive("fixtures.lambda", fx.lambda);
    ok &= c.non_negative(
        "fixtures.force_filter",
        "a time in seconds",
        fx.force_filter,
    );
    let f = &fx.free;
    let mass = f.mass.unwrap_or(mass);
    ok &= c.positive("fixtures.free.mass", mass)
        & c.positive("fixtures.free.rest_speed", f.rest_speed)
        & c.positive("fixtures.free.max_turn_rate", f.max_turn_rate);
    let frame = A::FRAME;
    if let (Some(_), Some(i)) = (frame.heading, f.inertia) {
        ok &= c.positive("fixtures.free.inertia", i);
    } else if f.inertia.is_some() {
        c.err(
            "fixtures.free.inertia",
            "only Scooter turns: the planar cobots have no rotational inertia to set".into(),
        );
        ok = false;
    }
    let servo_spec = spec.plant.servo.unwrap_or_default();
    let servo = servo_spec.rate_limit;
    // The servos' time constant, and the steering's whole response time (with the
    // heading loop's).
    let servo_lag = 1.0 / servo_spec.bandwidth.max(1e-9);
    if f.max_turn_rate > servo {
        c.err(
            "fixtures.free.max_turn_rate",
            format!(
                "{} rad/s is faster than the servos can steer ({servo} rad/s)",
                f.max_turn_rate
            ),
        );
        ok = false;
    }
    let lag = 1.0 / spec.controller.heading_gain.max(1e-9) + servo_lag;
    let mut walls = Vec::with_capacity(fx.walls.len());
    for (i, w) in fx.walls.iter().enumerate() {
        let key = |k: &str| format!("fixtures.walls.{i}.{k}");
        let lambda = w.lambda.unwrap_or(fx.lambda);
        ok &= c.positive(&key("lambda"), lambda)
            & c.positive(&key("max_accel"), w.max_accel)
            & c.non_negative(&key("release_force"), "a force", w.release_force);
        let points = match (w.point, &w.points, w.outline) {
            (None, None, false) => vec![[0.0, 0.0]],
            (Some(p), None, false) => vec![p],
            (None, Some(p), false) if !p.is_empty() => p.clone(),
            (None, Some(_), false) => {
                c.err(&key("points"), "give at least one point".into());
                ok = false;
                continue;
            }
            (None, None, true) => guarded_outline(&model.outline()),
            _ => {
                c.err(
                    &key("point"),
                    "give one of `point`, `points` or `outline = true`".into(),
                );
                ok = false;
                continue;
            }
        };
        if frame.heading.is_none() && (w.outline || points.iter().any(|p| *p != [0.0, 0.0])) {
            let k = if w.outline {
                "outline"
            } else if w.points.is_some() {
                "points"
            } else {
                "point"
            };
            c.err(&key(k), "only Scooter has a chassis to choose points on; the planar cobots guard their end-effector".into());
            ok = false;
        }
        for (j, p) in points.iter().enumerate() {
            let k = if w.points.is_some() {
                format!("points.{j}")
            } else {
                "point".to_string()
            };
            ok &= c.finite(&key(&format!("{k}.0")), p[0]) & c.finite(&key(&format!("{k}.1")), p[1]);
        }
        let contour = match (w.shape, w.around) {
            (Some(_), Some(_)) => {
                c.err(&key("around"), "give `shape` or `around`, not both".into());
                ok = false;
                continue;
            }
            (None, None) => {
                c.err(
                    &key("shape"),
                    "a wall needs `shape` (\"polygon\" or \"circle\") or `around` (an obstacle's index)".into(),
                );
                ok = false;
                continue;
            }
            (None, Some(j)) => {
                let Some(o) = spec.obstacles.get(j) else {
                    c.err(
                        &key("around"),
                        format!(
                            "there is no obstacle {j} (the world has {})",
                            spec.obstacles.len()
                        ),
                    );
                    ok = false;
                    continue;
                };
                let Some(margin) = w.margin else {
                    c.err(&key("margin"), "a wall around an obstacle needs `margin`: how far outside it the wall stands, m (positive)".into());
                    ok = false;
                    continue;
                };
                if !c.positive(&key("margin"), margin) {
                    ok = false;
                    continue;
                }
                match around::<N>(o, margin) {
                    Some(contour) => contour.map_err(|e| (key("around"), e)),
                    // The obstacle's own problem is reported at its key.
                    None => {
                        ok = false;
                        continue;
                    }
                }
            }
            (Some(ShapeSpec::Polygon), None) => {
                if w.center.is_some() || w.radius.is_some() {
                    c.err(
                        &key(if w.center.is_some() {
                            "center"
                        } else {
                            "radius"
                        }),
                        "a polygon has vertices, not a centre and radius".into(),
                    );
                }
                let Some(v) = &w.vertices else {
                    c.err(
                        &key("vertices"),
                        "a polygon wall needs its vertices [[x, y], ...]".into(),
                    );
                    ok = false;
                    continue;
                };
                // Sharp corners (radius 0) cannot be followed while moving.
                let mut finite = c.positive(&key("corner_radius"), w.corner_radius);
                for (j, p) in v.iter().enumerate() {
                    finite &= c.finite(&key(&format!("vertices.{j}.0")), p[0])
                        & c.finite(&key(&format!("vertices.{j}.1")), p[1]);
                }
                if !finite {
                    ok = false;
                    continue;
                }
                Contour::<N>::rounded_polygon(v, w.corner_radius).map_err(|e| {
                    (
                        if matches!(e, ContourError::RadiusTooLarge { .. }) {
                            key("corner_radius")
                        } else {
                            key("vertices")
                        },
                        e,
                    )
                })
            }
            (Some(ShapeSpec::Circle), None) => {
                if w.vertices.is_some() {
                    c.err(
                        &key("vertices"),
                        "a circle has a centre and radius, not vertices".into(),
                    );
                }
                let (Some(center), Some(radius)) = (w.center, w.radius) else {
                    c.err(
                        &key("radius"),
                        "a circle wall needs `center` [x, y] and `radius`".into(),
                    );
                    ok = false;
                    continue;
                };
                if !(c.finite(&key("center.0"), center[0])
                    & c.finite(&key("center.1"), center[1])
                    & c.positive(&key("radius"), radius))
                {
                    ok = false;
                    continue;
                }
                Contour::<N>::circle(center, radius).map_err(|e| (key("radius"), e))
            }
        };
        match contour {
            Ok(contour) => {
                let forbid = match w.forbid {
                    ForbidSpec::Inside => Forbid::Inside,
                    ForbidSpec::Outside => Forbid::Outside,
                };
                let law = WallLaw {
                    lambda,
                    max_accel: w.max_accel,
                    lag,
                    release_force: w.release_force,
                    mass,
                };
                let wall = Wall::new(contour, forbid, points, law, frame);
                let depth = wall.penetration(config);
                if depth > 0.0 {
                    let at = wall.clearance(config, &SVector::zeros());
                    c.err(&key("forbid"), format!("the cobot starts inside this wall's forbidden side: guarded point {} is {depth:.4} m deep (move initial.config, or the wall)", at.point));
                    ok = false;
                }
                walls.push(wall);
            }
            Err((k, e)) => {
                c.err(&k, e.to_string());
                ok = false;
            }
        }
    }
    let mut guides = Vec::with_capacity(fx.guides.len());
    for (j, g) in fx.guides.iter().enumerate() {
        let key = |k: &str| format!("fixtures.guides.{j}.{k}");
        let lambda = g.lambda.unwrap_or(fx.lambda);
        ok &= c.positive(&key("lambda"), lambda)
            & c.positive(&key("capture_radius"), g.capture_radius);
        if !(g.capture_angle.is_finite() && g.capture_angle > 0.0 && g.capture_angle < 90.0) {
            c.err(
                &key("capture_angle"),
                format!("must be between 0 and 90 degrees (got {})", g.capture_angle),
            );
            ok = false;
        }
        if let Some(r) = g.release_force {
            ok &= c.positive(&key("release_force"), r);
        }
        let Some(p) = path::<N>(c, &key("path"), &g.path) else {
            ok = false;
            continue;
        };
        guides.push(Guide {
            path: p,
            capture_radius: g.capture_radius,
            capture_alignment: g.capture_angle.to_radians().cos(),
            release_force: g.release_force,
            gains: Gains::double_pole(lambda),
            max_accel: 3.0,
        });
    }
    // Without a given inertia the heading's is the plant's own, set at the run's start.
    let mut free = FreeMode::new(
        mass,
        frame.heading.map(|h| (h, f.inertia.unwrap_or(1.0))),
        f.rest_speed,
        f.max_turn_rate,
        servo,
    );
    if f.inertia.is_none() {
        free.inherit = frame.heading;
    }
    ok.then(|| {
        let mut set = FixtureSet::new(
            model.clone(),
            free,
            walls,
            guides,
            spec.controller.heading_gain,
            spec.controller.min_alignment,
            direction,
        );
        set.steering_budget = 0.5 * servo;
        set.servo_lag = servo_lag;
        set.force_filter = fx.force_filter;
        set
    })
}

/// The boundary `margin` outside obstacle `o`: its outline grown by a disc of that
/// radius (a box's or convex polygon's edges moved out, its corners rounded about
/// the vertices; a round obstacle's radius grown). `None` when the obstacle itself
/// is malformed (reported at its own keys).
fn around<const N: usize>(
    o: &ObstacleSpec,
    margin: f64,
) -> Option<Result<Contour<N>, ContourError>> {
    let (s, c) = o.angle.sin_cos();
    let place = |p: [f64; 2]| {
        [
            o.center[0] + c * p[0] - s * p[1],
            o.center[1] + s * p[0] + c * p[1],
        ]
    };
    let corners: Vec<[f64; 2]> = match o.shape {
        ObstacleShapeSpec::Ball | ObstacleShapeSpec::Cylinder => {
            let r = o.radius.filter(|r| r.is_finite() && *r > 0.0)?;
            return Some(Contour::circle(o.center, r + margin));
        }
        ObstacleShapeSpec::Box => {
            let [a, b] = o
                .half_extents
                .filter(|h| h.iter().all(|x| x.is_finite() && *x > 0.0))?;
            let (a, b) = (a + margin, b + margin);
            vec![[-a, -b], [a, -b], [a, b], [-a, b]]
        }
        ObstacleShapeSpec::Polygon => {
            let v = o.vertices.as_ref().filter(|v| v.len() >= 3)?;
            let n = v.len();
            // Counter-clockwise or not, the outward normal of edge i is on the side
            // away from the centroid.
            let centroid = v.iter().fold([0.0, 0.0], |a, p| {
                [a[0] + p[0] / n as f64, a[1] + p[1] / n as f64]
            });
            let normal = |i: usize| {
                let (p, q) = (v[i], v[(i + 1) % n]);
                let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                let len = (dx * dx + dy * dy).sqrt();
                let mut m = [dy / len, -dx / len];
                if m[0] * (p[0] - centroid[0]) + m[1] * (p[1] - centroid[1]) < 0.0 {
                    m = [-m[0], -m[1]];
                }
                m
            };
            (0..n)
                .map(|i| {
                    let (a, b) = (normal((i + n - 1) % n), normal(i));
                    let k = margin / (1.0 + a[0] * b[0] + a[1] * b[1]);
                    [v[i][0] + k * (a[0] + b[0]), v[i][1] + k * (a[1] + b[1])]
                })
                .collect()
        }
    };
    let placed: Vec<[f64; 2]> = corners.into_iter().map(place).collect();
    Some(Contour::rounded_polygon(&placed, margin))
}
