//! The controller block as the sampled loop sees it: readings in, steering
//! commands out, its own state inside. The path follower of one planned path and
//! the virtual-fixture set (free mode, walls, guides) are two implementations;
//! the loop, the supervisor and the recordings do not know which one runs.

use super::{
    steer_along, ControlError, Direction, FollowerState, LawOutput, PathFollower, Sensors,
    SteeringCommand,
};
use crate::cobot::{Architecture, Forward};
use crate::path::PathPoint;
use std::fmt;

/// What the controller is doing: logged as the CSV column `mode` (its code) and
/// `fixture` (the index within its kind).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Following the world's planned path.
    Path,
    /// The supervisor holds the steering (a detected fault).
    Hold,
    /// Free mode: the virtual caster.
    Free,
    /// Following the boundary of wall `i`.
    Wall(usize),
    /// Held on guide path `i`.
    Guide(usize),
}

impl Mode {
    /// The `mode` column: 0 path, 1 hold, 2 free, 3 wall, 4 guide.
    pub fn code(&self) -> f64 {
        match self {
            Mode::Path => 0.0,
            Mode::Hold => 1.0,
            Mode::Free => 2.0,
            Mode::Wall(_) => 3.0,
            Mode::Guide(_) => 4.0,
        }
    }
    /// The `fixture` column: the wall's or guide's index, -1 otherwise.
    pub fn fixture(&self) -> f64 {
        match self {
            Mode::Wall(i) | Mode::Guide(i) => *i as f64,
            _ => -1.0,
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mode::Path => write!(f, "path"),
            Mode::Hold => write!(f, "hold"),
            Mode::Free => write!(f, "free"),
            Mode::Wall(i) => write!(f, "wall {i}"),
            Mode::Guide(i) => write!(f, "guide {i}"),
        }
    }
}

/// Why the fixture set switched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Why {
    /// A guarded point moving into a wall came `distance` m from it (negative:
    /// inside), within its engagement distance `reach` for the point's approach
    /// at `speed` m/s along the wall's normal.
    Reached {
        distance: f64,
        reach: f64,
        speed: f64,
    },
    /// The handle force points back into the allowed side by `force` N, `after` s
    /// after the sensed force first turned that way.
    Released { force: f64, after: f64 },
    /// Within `distance` of a guide with `|T . T_p| = alignment`.
    Captured { distance: f64, alignment: f64 },
    /// The force across the guide, N, exceeded its release threshold.
    BrokeAway { force: f64 },
    /// Round an obstacle's corner the wall would have asked `accel` (m/s^2) of the
    /// grip, more than it allows: the cobot goes on straight, off the boundary.
    Corner { accel: f64 },
    /// The fixture set was switched off: free motion until it is on again.
    Off,
}

impl fmt::Display for Why {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // Inside the wall already (a hold or a skid let it in): taken where
            // it is, not reached.
            Why::Reached { distance, .. } if *distance < 0.0 => write!(
                f,
                "inside the wall ({:.1} mm in): taken at once",
                -distance * 1e3
            ),
            Why::Reached {
                distance,
                reach,
                speed,
            } => write!(
                f,
                "reached the wall ({:.1} mm from it, within the {:.1} mm a stop from {speed:.3} m/s toward it needs)",
                distance * 1e3,
                reach * 1e3
            ),
            Why::Released { force, after } => write!(
                f,
                "the handle force points back into the allowed side ({force:.2} N, {:.0} ms after it turned)",
                after * 1e3
            ),
            Why::Captured {
                distance,
                alignment,
            } => write!(
                f,
                "captured ({:.1} mm off, T . T_p = {alignment:.3})",
                distance * 1e3
            ),
            Why::BrokeAway { force } => {
                write!(f, "the force across the guide ({force:.1} N) broke away")
            }
            Why::Corner { accel } => write!(
                f,
                "the corner asks {accel:.1} m/s^2 sideways, more than the wall allows: on straight, off the boundary"
            ),
            Why::Off => write!(f, "the fixtures were switched off"),
        }
    }
}

/// Something the controller wants in the event log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlEvent {
    /// The rolling direction reversed.
    Reversal,
    /// A CVT is at its steering singularity.
    CvtSingular,
    Switch {
        from: Mode,
        to: Mode,
        why: Why,
    },
}

/// A few events per update, without allocating.
#[derive(Clone, Copy, Debug, Default)]
pub struct ControlEvents {
    list: [Option<ControlEvent>; 4],
}

impl ControlEvents {
    pub fn push(&mut self, e: ControlEvent) {
        if let Some(slot) = self.list.iter_mut().find(|s| s.is_none()) {
            *slot = Some(e);
        }
    }
    pub fn iter(&self) -> impl Iterator<Item = &ControlEvent> {
        self.list.iter().flatten()
    }
}

/// One update's result.
#[derive(Clone, Copy, Debug)]
pub struct ControlOutput<const C: usize> {
    pub command: SteeringCommand<C>,
    /// Speed along the sensed direction of motion, `s_dot`.
    pub speed: f64,
    /// Following: `T . T_p`; free mode: the cosine between the motion and the
    /// free body's acceleration (1 when the cobot moves where the force pushes).
    pub alignment: f64,
}

/// The active reference, for the logs: `s_p`, `s_p'` and the point on the path.
#[derive(Clone, Copy, Debug)]
pub struct Reference<const N: usize> {
    pub sp: f64,
    pub dsp: f64,
    pub point: PathPoint<N>,
}

/// A controller the sampled loop can drive.
pub trait Controller<const N: usize, const C: usize> {
    /// The model's forward transformation of the readings (once per step).
    fn forward(&self, sensors: &Sensors<N, C>) -> Forward<N>;
    /// One update from trusted readings: the discrete part (reversals, switching)
    /// and the law.
    fn update(
        &mut self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        dt: f64,
        events: &mut ControlEvents,
    ) -> Result<ControlOutput<C>, ControlError>;
    /// Integrates the controller's continuous state over the control period after
    /// the last `update` (nothing when that update did not run).
    fn advance(&mut self, dt: f64);
    /// The passive hold's steering: every CVT into agreement about the current motion.
    fn align(&self, sensors: &Sensors<N, C>, fwd: &Forward<N>) -> SteeringCommand<C>;
    /// Takes up the task again after a hold.
    fn reacquire(&mut self, sensors: &Sensors<N, C>, fwd: &Forward<N>);
    fn mode(&self) -> Mode;
    /// The reference point it follows, if it follows one.
    fn reference(&self) -> Option<Reference<N>>;
    /// How far the true configuration is inside a forbidden region, m (0 outside).
    fn penetration(&self, _config: &nalgebra::SVector<f64, N>) -> f64 {
        0.0
    }
    /// The direction of motion its last update chose, `T_c` and `T_c'`, where it
    /// chose one (what a user's fixture could start from).
    fn direction(&self) -> Option<Direction<N>> {
        None
    }
    /// Whether it is a fixture set, which [`Controller::set_fixtures`] switches.
    fn has_fixtures(&self) -> bool {
        false
    }
    /// Whether its fixtures are on (`None`: it has none).
    fn fixtures_on(&self) -> Option<bool> {
        None
    }
    /// Switches the fixtures on or off (off: free mode, whatever the walls and
    /// guides); `false` when the controller has no fixtures to switch.
    fn set_fixtures(&mut self, _on: bool) -> bool {
        false
    }
    /// The steering that realises a direction chosen outside the controller (a
    /// user's fixture), through the controller's model: [`steer_along`].
    fn steer_along(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        direction: &Direction<N>,
    ) -> SteeringCommand<C>;
}

/// The path follower of one planned path with its state.
#[derive(Clone, Debug)]
pub struct PathControl<A, const N: usize, const C: usize> {
    pub follower: PathFollower<A, N, C>,
    pub state: FollowerState<N>,
    /// The last law output and the speed it was computed at, for `advance`.
    last: Option<(LawOutput<N>, f64)>,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> PathControl<A, N, C> {
    pub fn new(follower: PathFollower<A, N, C>, state: FollowerState<N>) -> Self {
        PathControl {
            follower,
            state,
            last: None,
        }
    }

    /// Observe, law and steer at the readings: the follower's whole update.
    pub fn follow(
        &mut self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        events: &mut ControlEvents,
    ) -> Result<ControlOutput<C>, ControlError> {
        if self.follower.observe(sensors, fwd, &mut self.state) {
            events.push(ControlEvent::Reversal);
        }
        let law = self.follower.law(sensors, fwd, &self.state)?;
        self.state.cross_check(law.alignment)?;
        let speed = law.tangent.dot(&sensors.velocity);
        let (command, singular) = self.follower.steer(sensors, &law, &self.state, speed);
        if singular {
            events.push(ControlEvent::CvtSingular);
        }
        self.last = Some((law, speed));
        Ok(ControlOutput {
            command,
            speed,
            alignment: law.alignment,
        })
    }
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> Controller<N, C>
    for PathControl<A, N, C>
{
    fn forward(&self, sensors: &Sensors<N, C>) -> Forward<N> {
        self.follower.forward(sensors)
    }

    fn update(
        &mut self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        _dt: f64,
        events: &mut ControlEvents,
    ) -> Result<ControlOutput<C>, ControlError> {
        self.follow(sensors, fwd, events)
    }

    fn advance(&mut self, dt: f64) {
        if let Some((law, speed)) = self.last.take() {
            self.state.advance(&law, speed * dt);
        }
    }

    fn align(&self, sensors: &Sensors<N, C>, fwd: &Forward<N>) -> SteeringCommand<C> {
        self.follower.align(sensors, fwd, &self.state)
    }

    fn reacquire(&mut self, sensors: &Sensors<N, C>, fwd: &Forward<N>) {
        self.follower.reacquire(sensors, fwd, &mut self.state);
    }

    fn mode(&self) -> Mode {
        Mode::Path
    }

    fn direction(&self) -> Option<Direction<N>> {
        self.last.map(|(law, _)| Direction {
            tangent: self.state.tc,
            curvature: law.kn,
        })
    }

    fn steer_along(
        &self,
        sensors: &Sensors<N, C>,
        fwd: &Forward<N>,
        direction: &Direction<N>,
    ) -> SteeringCommand<C> {
        steer_along(
            &self.follower.model,
            self.follower.heading_gain,
            sensors,
            fwd,
            direction,
        )
    }

    fn reference(&self) -> Option<Reference<N>> {
        Some(Reference {
            sp: self.state.sp,
            dsp: self.state.dsp,
            point: self.follower.path.eval(self.state.sp),
        })
    }
}
