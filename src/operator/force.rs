//! Force operators: the simulated human of the physics plant. Each gives a
//! generalised force in task coordinates (for Scooter a force and a torque about
//! the chassis reference point; for the jib a force on the cart).

use super::human::{Handle, Human, HumanState};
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
    /// A person who reacts: the arm's impedance pulling the handle along the intent.
    Human(Box<Human>),
}

/// What an operator remembers between steps (the law is pure: the loop keeps this
/// and passes it in), and the hand as the last step left it, for the rows.
#[derive(Clone, Debug)]
pub struct OperatorState {
    pub human: Option<HumanState>,
    pub hand: Hand,
}

/// The person's hand at one step: where the handle is and how it moves, the force
/// on it, and (a person who reacts) the intent and the distance to its path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hand {
    pub point: [f64; 2],
    pub velocity: [f64; 2],
    pub force: [f64; 2],
    /// The intended hand position (NaN without an intent).
    pub intent: [f64; 2],
    /// Distance from the handle to the intended path, m (NaN without an intent).
    pub path_error: f64,
    /// The person's power into the cobot, `wrench . velocity`, W.
    pub power: f64,
    /// Targets reached so far (in any order), of how many, and whether the last.
    pub reached: usize,
    pub targets: usize,
    pub arrived: bool,
}

impl Default for Hand {
    fn default() -> Self {
        Hand {
            point: [0.0; 2],
            velocity: [0.0; 2],
            force: [0.0; 2],
            intent: [f64::NAN; 2],
            path_error: f64::NAN,
            power: 0.0,
            reached: 0,
            targets: 0,
            arrived: false,
        }
    }
}

impl<const N: usize> ForceOperator<N> {
    /// The state at the start of a run, from what the person sees there; `dt` is
    /// the control period.
    pub fn start(&self, v: &OperatorView<N>, dt: f64) -> OperatorState {
        let human = match self {
            ForceOperator::Human(h) => Some(h.start(v.handle, v.frame.angle(&v.config), dt)),
            _ => None,
        };
        OperatorState {
            human,
            hand: Hand {
                point: v.handle,
                ..Hand::default()
            },
        }
    }

    /// The generalised force on the cobot, held for the coming `period` (s); the
    /// hand it leaves in `state` (where the handle is and how it moves, and a
    /// person's intent: the loop adds the force it applies, faults and wavering
    /// included).
    pub fn wrench(
        &self,
        state: &mut OperatorState,
        v: &OperatorView<N>,
        period: f64,
    ) -> SVector<f64, N> {
        // The handle's velocity, a point of the rigid body.
        let arm = nalgebra::Vector2::from(v.handle) - v.frame.origin(&v.config);
        let hv = v.frame.point_velocity(&v.velocity, &arm);
        let mut hand = Hand {
            point: v.handle,
            velocity: [hv.x, hv.y],
            ..Hand::default()
        };
        let q = self.generalised(state, &mut hand, v, period);
        state.hand = hand;
        q
    }

    fn generalised(
        &self,
        state: &mut OperatorState,
        hand: &mut Hand,
        v: &OperatorView<N>,
        period: f64,
    ) -> SVector<f64, N> {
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
                at_handle(v, fx, fy, f[2])
            }
            ForceOperator::Goal {
                goal,
                stiffness,
                damping,
            } => {
                let hv = hand.velocity;
                let fx = stiffness * (goal[0] - v.handle[0]) - damping * hv[0];
                let fy = stiffness * (goal[1] - v.handle[1]) - damping * hv[1];
                at_handle(v, fx, fy, 0.0)
            }
            ForceOperator::Human(h) => {
                let Some(s) = state.human.as_mut() else {
                    return SVector::zeros();
                };
                let at = Handle {
                    point: v.handle,
                    velocity: hand.velocity,
                    heading: v.frame.angle(&v.config),
                    turn: v.frame.heading.map_or(0.0, |i| v.velocity[i]),
                };
                let p = h.pull(s, v.time, &at, period);
                hand.intent = p.intent;
                hand.path_error = p.path_error;
                hand.reached = s.reached;
                hand.targets = h.targets.len();
                hand.arrived = s.arrived;
                at_handle(v, p.force[0], p.force[1], p.torque)
            }
        }
    }
}

/// The generalised force of a force `(fx, fy)` and a torque `tz` on the handle,
/// in the world's floor plane.
pub fn at_handle<const N: usize>(
    v: &OperatorView<N>,
    fx: f64,
    fy: f64,
    tz: f64,
) -> SVector<f64, N> {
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
