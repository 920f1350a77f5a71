//! Force operators: the simulated human of the physics plant. Each gives a
//! generalised force in task coordinates (for Scooter a force and a torque about
//! the chassis reference point; for the jib a force on the cart).

use super::Profile;
use nalgebra::SVector;

/// What the human feels of the cobot at one instant.
#[derive(Clone, Copy, Debug)]
pub struct OperatorView<const N: usize> {
    pub time: f64,
    pub config: SVector<f64, N>,
    pub velocity: SVector<f64, N>,
    /// The allowed direction (unit, sign continuous in time).
    pub direction: SVector<f64, N>,
    /// Apparent mass along the allowed direction, `T^T M T`.
    pub apparent_mass: f64,
    /// Handle point in the world plane.
    pub handle: [f64; 2],
    /// How the configuration places the handle's body in the plane.
    pub frame: crate::cobot::BodyFrame,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    World,
    /// Scooter's chassis frame (rotated by theta).
    Body,
}

#[derive(Clone, Debug)]
pub enum ForceOperator<const N: usize> {
    /// Pushes along the allowed direction to follow a speed profile: feed-forward of
    /// the profile's acceleration through the apparent mass, plus `gain` (N per m/s)
    /// on the speed error.
    Speed { profile: Profile, gain: f64 },
    /// Keyframed forces (and Scooter torques) applied at the handle: `[t, fx, fy(, tz)]`,
    /// linear or held between keys.
    Script {
        keys: Vec<(f64, [f64; 3])>,
        frame: Frame,
        hold: bool,
    },
    /// A spring-damper pull of the handle toward a goal point.
    Goal {
        goal: [f64; 2],
        stiffness: f64,
        damping: f64,
    },
}

impl<const N: usize> ForceOperator<N> {
    /// The generalised force on the cobot, held for the coming `period` (s).
    pub fn wrench(&self, v: &OperatorView<N>, period: f64) -> SVector<f64, N> {
        match self {
            ForceOperator::Speed { profile, gain } => {
                let t = v.time;
                // The profile's mean slope over the period the force is held: a
                // derivative at t would decelerate for a whole step past a last knot.
                let accel = (profile.at(t + 0.5 * period) - profile.at(t - 0.5 * period)) / period;
                let along = v.direction.dot(&v.velocity);
                v.direction * (v.apparent_mass * accel + gain * (profile.at(t) - along))
            }
            ForceOperator::Script { keys, frame, hold } => {
                let f = interpolate(keys, v.time, *hold);
                let (fx, fy) = if *frame == Frame::Body {
                    let (s, c) = v.frame.angle(&v.config).sin_cos();
                    (c * f[0] - s * f[1], s * f[0] + c * f[1])
                } else {
                    (f[0], f[1])
                };
                self.at_handle(v, fx, fy, f[2])
            }
            ForceOperator::Goal {
                goal,
                stiffness,
                damping,
            } => {
                // The handle's velocity, a point of the rigid body.
                let arm = nalgebra::Vector2::from(v.handle) - v.frame.origin(&v.config);
                let hv = v.frame.point_velocity(&v.velocity, &arm);
                let fx = stiffness * (goal[0] - v.handle[0]) - damping * hv.x;
                let fy = stiffness * (goal[1] - v.handle[1]) - damping * hv.y;
                self.at_handle(v, fx, fy, 0.0)
            }
        }
    }

    fn at_handle(&self, v: &OperatorView<N>, fx: f64, fy: f64, tz: f64) -> SVector<f64, N> {
        let mut q = SVector::<f64, N>::zeros();
        q[0] = fx;
        q[1] = fy;
        // A force at the handle off the reference point also turns the body.
        if let Some(h) = v.frame.heading {
            let (dx, dy) = (v.handle[0] - v.config[0], v.handle[1] - v.config[1]);
            q[h] = tz + dx * fy - dy * fx;
        }
        q
    }
}

/// Linear (or held) interpolation of keyframes sorted by time; constant outside.
pub fn interpolate(keys: &[(f64, [f64; 3])], t: f64, hold: bool) -> [f64; 3] {
    if keys.is_empty() {
        return [0.0; 3];
    }
    if t <= keys[0].0 {
        return keys[0].1;
    }
    let i = keys.partition_point(|k| k.0 <= t);
    if i >= keys.len() {
        return keys[keys.len() - 1].1;
    }
    let (t0, a) = keys[i - 1];
    let (t1, b) = keys[i];
    if hold {
        return a;
    }
    let w = (t - t0) / (t1 - t0);
    [
        a[0] + (b[0] - a[0]) * w,
        a[1] + (b[1] - a[1]) * w,
        a[2] + (b[2] - a[2]) * w,
    ]
}

/// Reads a force log, CSV `t,fx,fy[,tz]` with an optional header line. Errors name
/// the line.
pub fn read_force_log(text: &str) -> Result<Vec<(f64, [f64; 3])>, String> {
    let mut keys: Vec<(f64, [f64; 3])> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = cols.iter().map(|c| c.parse::<f64>()).collect();
        let nums = match nums {
            Ok(v) => v,
            Err(_) if keys.is_empty() && n == 0 => continue, // a header
            Err(_) => return Err(format!("line {}: not numbers: `{line}`", n + 1)),
        };
        if nums.len() != 3 && nums.len() != 4 {
            return Err(format!(
                "line {}: expected t,fx,fy[,tz], got {} columns",
                n + 1,
                nums.len()
            ));
        }
        if nums.iter().any(|v| !v.is_finite()) {
            return Err(format!("line {}: values must be finite", n + 1));
        }
        if let Some(last) = keys.last() {
            if nums[0] <= last.0 {
                return Err(format!(
                    "line {}: time {} is not after the previous row's {}",
                    n + 1,
                    nums[0],
                    last.0
                ));
            }
        }
        keys.push((
            nums[0],
            [nums[1], nums[2], nums.get(3).copied().unwrap_or(0.0)],
        ));
    }
    if keys.is_empty() {
        return Err("the log has no rows".into());
    }
    Ok(keys)
}
