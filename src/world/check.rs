//! Collecting problems while resolving a world, and the pieces every section
//! resolves alike: numbers, vectors and paths.

use super::schema::{PathSpec, Turn};
use super::Problem;
use crate::path::{Helix, Line, Path, Spline};
use nalgebra::SVector;
use std::sync::Arc;

/// The heaviest body a world may have, kg: past it the physics plant's step no
/// longer resolves the lighter bodies' motion against it (docs/worlds.md).
pub const MAX_MASS: f64 = 1e6;

/// Collects problems while building.
#[derive(Default)]
pub(super) struct Check(pub(super) Vec<Problem>);

impl Check {
    pub(super) fn err(&mut self, key: &str, msg: String) {
        self.0.push(Problem::error(key, msg));
    }
    pub(super) fn warn(&mut self, key: &str, msg: String) {
        self.0.push(Problem::warning(key, msg));
    }
    pub(super) fn finite(&mut self, key: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.err(key, format!("must be a finite number (got {v})"));
            false
        }
    }
    pub(super) fn positive(&mut self, key: &str, v: f64) -> bool {
        if self.finite(key, v) && v <= 0.0 {
            self.err(key, format!("must be positive (got {v})"));
            return false;
        }
        v.is_finite()
    }
    /// A whole number within its range.
    pub(super) fn count<const MIN: u64, const MAX: u64>(
        &mut self,
        key: &str,
        n: super::schema::Count<MIN, MAX>,
    ) -> bool {
        match n.problem() {
            Some(why) => {
                self.err(key, why);
                false
            }
            None => true,
        }
    }
    /// A body's mass, kg: positive and at most [`MAX_MASS`].
    pub(super) fn mass(&mut self, key: &str, v: f64) -> bool {
        if !self.positive(key, v) {
            return false;
        }
        if v > MAX_MASS {
            self.err(key, format!("a mass of {v:e} kg is beyond what the plant's step resolves (at most {MAX_MASS:e} kg)"));
            return false;
        }
        true
    }
    /// A finite number `>= 0`; `what` names it in the message ("a friction
    /// coefficient", "a number of seconds").
    pub(super) fn non_negative(&mut self, key: &str, what: &str, v: f64) -> bool {
        if v.is_finite() && v >= 0.0 {
            true
        } else {
            self.err(
                key,
                format!("{what} must be a finite number >= 0 (got {v})"),
            );
            false
        }
    }
    pub(super) fn vector<const N: usize>(
        &mut self,
        key: &str,
        v: &[f64],
    ) -> Option<SVector<f64, N>> {
        if v.len() != N {
            self.err(
                key,
                format!("must have {N} components for this cobot (got {})", v.len()),
            );
            return None;
        }
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            ok &= self.finite(&format!("{key}.{i}"), *x);
        }
        ok.then(|| SVector::<f64, N>::from_column_slice(v))
    }
}

/// A path of the task space from its section of the world (`prefix` names it).
pub(super) fn path<const N: usize>(
    c: &mut Check,
    prefix: &str,
    spec: &PathSpec,
) -> Option<Arc<dyn Path<N>>> {
    match spec {
        PathSpec::Line { point, direction } => {
            let p = c.vector::<N>(&format!("{prefix}.point"), point)?;
            let d = c.vector::<N>(&format!("{prefix}.direction"), direction)?;
            match Line::new(p, d) {
                Some(l) => Some(Arc::new(l)),
                None => {
                    c.err(&format!("{prefix}.direction"), "must not be zero".into());
                    None
                }
            }
        }
        PathSpec::Circle {
            center,
            radius,
            start_angle,
            theta,
            turn,
        } => {
            let ok = c.positive(&format!("{prefix}.radius"), *radius)
                & c.finite(&format!("{prefix}.center.0"), center[0])
                & c.finite(&format!("{prefix}.center.1"), center[1])
                & c.finite(&format!("{prefix}.start_angle"), *start_angle)
                & c.finite(&format!("{prefix}.theta"), *theta);
            ok.then(|| {
                Arc::new(Helix::<N> {
                    center: *center,
                    radius: *radius,
                    start_angle: *start_angle,
                    start_height: *theta,
                    pitch: 0.0,
                    turn: turn_sign(*turn),
                    hold: 0.0,
                }) as Arc<dyn Path<N>>
            })
        }
        PathSpec::Helix {
            center,
            radius,
            pitch,
            start_angle,
            start_theta,
            turn,
            theta,
        } => {
            if N < 3 {
                c.err(&format!("{prefix}.kind"), "a helix climbs in a third task coordinate (Scooter's theta, a SCARA arm's z): this cobot has two (use a circle)".into());
                return None;
            }
            if N == 3 && *theta != 0.0 {
                c.err(&format!("{prefix}.theta"), "the held heading is a SCARA arm's (x, y, z, theta): here theta itself climbs from start_theta".into());
                return None;
            }
            let ok = c.positive(&format!("{prefix}.radius"), *radius)
                & c.finite(&format!("{prefix}.pitch"), *pitch)
                & c.finite(&format!("{prefix}.center.0"), center[0])
                & c.finite(&format!("{prefix}.center.1"), center[1])
                & c.finite(&format!("{prefix}.start_angle"), *start_angle)
                & c.finite(&format!("{prefix}.start_theta"), *start_theta)
                & c.finite(&format!("{prefix}.theta"), *theta);
            ok.then(|| {
                Arc::new(Helix::<N> {
                    center: *center,
                    radius: *radius,
                    start_angle: *start_angle,
                    start_height: *start_theta,
                    pitch: *pitch,
                    turn: turn_sign(*turn),
                    hold: *theta,
                }) as Arc<dyn Path<N>>
            })
        }
        PathSpec::Waypoints { points, closed } => {
            let mut pts = Vec::with_capacity(points.len());
            for (i, p) in points.iter().enumerate() {
                pts.push(c.vector::<N>(&format!("{prefix}.points.{i}"), p)?);
            }
            let spline = if *closed {
                Spline::closed(&pts)
            } else {
                Spline::new(&pts)
            };
            match spline {
                Ok(s) => {
                    // The spline is C2, but sharp turns between waypoints need a curvature the
                    // cobot cannot steer smoothly: flag radii under 1 cm.
                    if s.max_curvature() > 100.0 {
                        c.err(&format!("{prefix}.points"), format!("the waypoints turn too sharply: the smooth path through them bends to a radius of {:.4} (under 0.01); space the points out or smooth the corner", 1.0 / s.max_curvature()));
                        return None;
                    }
                    Some(Arc::new(s))
                }
                Err(crate::path::spline::SplineError::TooFewPoints) => {
                    c.err(
                        &format!("{prefix}.points"),
                        format!(
                            "a waypoint path needs at least 3 points (got {})",
                            pts.len()
                        ),
                    );
                    None
                }
                Err(crate::path::spline::SplineError::TooLarge) => {
                    c.err(&format!("{prefix}.points"), "the waypoints are too far apart to compute with (the path's length overflows)".into());
                    None
                }
                Err(crate::path::spline::SplineError::Cusp { segment, speed }) => {
                    c.err(
                        &format!("{prefix}.points.{}", segment + 1),
                        format!(
                            "the smooth path through the waypoints turns back on itself between waypoints {segment} and {} (a cusp: its speed along the chords falls to {speed:.1e} of the chords'); a path must not reverse: move or drop a waypoint, or make two paths",
                            segment + 1
                        ),
                    );
                    None
                }
                Err(crate::path::spline::SplineError::RepeatedPoint(0)) if *closed => {
                    c.err(
                        &format!("{prefix}.points.{}", pts.len() - 1),
                        "the last waypoint repeats the first: a closed path returns to its first point by itself; drop the repeat".into(),
                    );
                    None
                }
                Err(crate::path::spline::SplineError::RepeatedPoint(i)) => {
                    c.err(
                        &format!("{prefix}.points.{i}"),
                        format!("waypoint {i} repeats waypoint {}", i - 1),
                    );
                    None
                }
            }
        }
    }
}

fn turn_sign(t: Turn) -> f64 {
    match t {
        Turn::Ccw => 1.0,
        Turn::Cw => -1.0,
    }
}
