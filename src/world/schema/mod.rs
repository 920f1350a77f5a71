//! The world file format (docs/worlds.md): plain serde data, every field in the
//! units the documentation gives. Unknown keys are errors.

mod fixtures;

pub use fixtures::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorldFile {
    /// One line saying what the world shows (listed by `cobot worlds`).
    #[serde(default)]
    pub description: String,
    /// The architecture: "jib", "scooter", "unicycle" or "serial".
    pub cobot: CobotKind,
    /// A serial arm's task space: "planar" (x, y), "planar_pose" (x, y, theta) or
    /// "scara" (x, y, z, theta); by default the one its joint count gives.
    pub task: Option<TaskSpec>,
    /// A serial arm's joints, from the base out.
    #[serde(default)]
    pub joints: Vec<JointSpec>,
    /// A serial arm's CVTs, each coupling two joints.
    #[serde(default)]
    pub cvts: Vec<CvtSpec>,
    /// The true machine.
    #[serde(default)]
    pub plant: PlantSpec,
    /// The controller's model of the machine; omitted fields take the plant's.
    #[serde(default)]
    pub model: ModelSpec,
    pub path: PathSpec,
    #[serde(default)]
    pub controller: ControllerSpec,
    pub operator: OperatorSpec,
    #[serde(default)]
    pub sim: SimSpec,
    pub initial: InitialSpec,
    #[serde(default)]
    pub metrics: MetricsSpec,
    #[serde(default)]
    pub noise: NoiseSpec,
    /// Faults to inject (physics plant).
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Real obstacles the cobot can hit (physics plant).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// A payload the controller does not know (physics plant): a load on a rope
    /// from the jib's cart, or a box on Scooter's deck.
    pub payload: Option<PayloadFileSpec>,
    /// Virtual fixtures (physics plant). With them the controller is the fixture set
    /// (free mode, walls, guides), and `path` is only what the error columns and the
    /// metrics measure against.
    pub fixtures: Option<FixturesSpec>,
}

/// Free mode, walls and guides; see docs/worlds.md, "Virtual fixtures".
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FaultKindSpec {
    ServoStuck,
    ServoSlow,
    SensorDropout,
    SensorSpike,
    SensorNan,
    ForceSpike,
    SkipUpdate,
}

impl FaultKindSpec {
    /// The name a world file gives it.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKindSpec::ServoStuck => "servo_stuck",
            FaultKindSpec::ServoSlow => "servo_slow",
            FaultKindSpec::SensorDropout => "sensor_dropout",
            FaultKindSpec::SensorSpike => "sensor_spike",
            FaultKindSpec::SensorNan => "sensor_nan",
            FaultKindSpec::ForceSpike => "force_spike",
            FaultKindSpec::SkipUpdate => "skip_update",
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ChannelSpec {
    Config,
    Steering,
    Force,
}

/// One injected fault: `kind`, from `start` (s) for `duration` (s).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    pub kind: FaultKindSpec,
    pub start: f64,
    pub duration: f64,
    /// Servo faults: which CVT (default 0).
    pub cvt: Option<usize>,
    /// servo_slow: the rate limit's factor, 0..1.
    pub factor: Option<f64>,
    /// Sensor faults: "config", "steering" or "force".
    pub sensor: Option<ChannelSpec>,
    /// sensor_spike: the value added.
    pub magnitude: Option<f64>,
    /// force_spike: [fx, fy] or [fx, fy, tz], N (N m).
    pub force: Option<Vec<f64>>,
}

/// Gaussian noise, seeded by `sim.seed` (physics plant).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Standard deviation of each sensed configuration coordinate, task units.
    #[serde(default)]
    pub config: f64,
    /// Of each sensed steering angle, rad.
    #[serde(default)]
    pub steering: f64,
    /// Of each sensed handle-force component, N.
    #[serde(default)]
    pub force: f64,
    /// Of each component of the human's force: the operator's wavering, N (N m).
    #[serde(default)]
    pub operator: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CobotKind {
    Jib,
    Scooter,
    Unicycle,
    Serial,
}

impl CobotKind {
    /// The name a world file gives it.
    pub fn name(&self) -> &'static str {
        match self {
            CobotKind::Jib => "jib",
            CobotKind::Scooter => "scooter",
            CobotKind::Unicycle => "unicycle",
            CobotKind::Serial => "serial",
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TaskSpec {
    Planar,
    PlanarPose,
    Scara,
}

impl TaskSpec {
    /// How many task coordinates (and joints) it has.
    pub fn dimension(&self) -> usize {
        match self {
            TaskSpec::Planar => 2,
            TaskSpec::PlanarPose => 3,
            TaskSpec::Scara => 4,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            TaskSpec::Planar => "planar",
            TaskSpec::PlanarPose => "planar_pose",
            TaskSpec::Scara => "scara",
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum JointKindSpec {
    Revolute,
    Prismatic,
}

/// One joint of a serial arm and the link after it.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    pub kind: JointKindSpec,
    /// The axis in the frame before the joint (unit); a revolute joint's is
    /// [0, 0, 1] (the default) or [0, 0, -1].
    pub axis: Option<[f64; 3]>,
    /// The link to the next joint along the frame's x axis, m ...
    pub length: Option<f64>,
    /// ... or as a vector in the frame after the joint, m.
    pub link: Option<[f64; 3]>,
    /// The joint coordinate at the start, rad or m: it chooses the arm's branch
    /// (elbow up or down).
    #[serde(default)]
    pub start: f64,
    /// Physics plant: the link's mass, kg (default 2), and its bar's width, m
    /// (default 0.05).
    pub mass: Option<f64>,
    pub width: Option<f64>,
    /// Physics plant: the joint's limits, rad or m (none by default). Each is a
    /// one-sided row of the step's solve that holds the joint there.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

impl JointSpec {
    /// The joint's limits in words, `(min, max)`, `-inf` and `inf` where it has none.
    pub fn limits_text(&self) -> (String, String) {
        let end = |v: Option<f64>, none: &str| v.map_or(none.to_string(), |v| v.to_string());
        (end(self.min, "-inf"), end(self.max, "inf"))
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CvtKindSpec {
    Tetrahedral,
}

/// One CVT of a serial arm: `r_i = (q_j / rho_j, q_k / rho_k)`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CvtSpec {
    pub kind: CvtKindSpec,
    /// The two joints it couples, numbered from 0 in the order of `[[joints]]`.
    pub joints: [usize; 2],
    /// Their mechanical advantages `[rho_j, rho_k]` (default [1, 1]).
    pub advantage: Option<[f64; 2]>,
}

/// The controller's belief about one joint's link (omitted: the plant's).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelJointSpec {
    pub length: Option<f64>,
    pub link: Option<[f64; 3]>,
}

/// The controller's belief about one CVT's advantages.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelCvtSpec {
    pub advantage: Option<[f64; 2]>,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WheelSpec {
    /// Contact point in the chassis frame, m.
    pub x: f64,
    pub y: f64,
    /// Lateral friction coefficient (physics plant).
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// Creep: lateral slip speed per lateral force, (m/s)/N (physics plant).
    #[serde(default = "default_creep")]
    pub creep: f64,
    /// The steering sensor's calibration error: it reads the true angle plus this, rad.
    #[serde(default)]
    pub steering_offset: f64,
}

fn default_mu() -> f64 {
    DEFAULT_MU
}

/// Defaults of the physical description, written once.
pub const DEFAULT_MU: f64 = 0.8;
pub const DEFAULT_CHASSIS_MASS: f64 = 20.0;
pub const DEFAULT_THICKNESS: f64 = 0.05;
pub const DEFAULT_GRAVITY: f64 = 9.81;
pub const DEFAULT_BOOM_MASS: f64 = 15.0;
pub const DEFAULT_BOOM_LENGTH: f64 = 3.0;
pub const DEFAULT_CART_MASS: f64 = 10.0;
pub const DEFAULT_CVT_PRELOAD: f64 = 500.0;

/// Stiff but not rigid: 100 N of lateral load creeps at 0.1 mm/s. Perfectly rigid
/// wheels (creep 0) that disagree by even 1e-6 rad cannot roll together and skid;
/// real wheels creep (docs/theory.md section 9), which lets them share the load.
pub fn default_creep() -> f64 {
    1e-6
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// Jib: cable ratio (dimensionless); default 1.
    pub rho: Option<f64>,
    /// Jib: pivot position, m; default [0, 0].
    pub pivot: Option<[f64; 2]>,
    /// Scooter: the three wheels' contact points; default an equilateral triangle
    /// 0.25 m from the chassis reference point.
    pub wheels: Option<Vec<WheelSpec>>,
    /// Physics plant: chassis mass, kg (default 20).
    pub mass: Option<f64>,
    /// Physics plant: chassis plate thickness, m (default 0.05).
    pub thickness: Option<f64>,
    /// Physics plant: handle point in the chassis frame, m (default [0, 0]).
    pub handle: Option<[f64; 2]>,
    /// Physics plant: gravity for the wheels' normal loads, m/s^2 (default 9.81).
    pub gravity: Option<f64>,
    /// Physics plant: the steering servos.
    pub servo: Option<crate::actuators::ServoSpec>,
    /// Jib physics: boom mass (kg, default 15) and length (m, default 3).
    pub boom_mass: Option<f64>,
    pub boom_length: Option<f64>,
    /// Jib physics: cart mass, kg (default 10).
    pub cart_mass: Option<f64>,
    /// Jib physics: the CVT's friction coefficient (default 0.8), roller preload (N,
    /// default 500) and creep ((m/s)/N, default 1e-6).
    pub cvt_mu: Option<f64>,
    pub cvt_preload: Option<f64>,
    pub cvt_creep: Option<f64>,
    /// Jib: the CVT steering sensor's calibration error, rad (default 0).
    pub cvt_offset: Option<f64>,
    /// Serial arm: where its first joint sits, m (default [0, 0, 0]).
    pub base: Option<[f64; 3]>,
}

impl PlantSpec {
    pub fn chassis_mass(&self) -> f64 {
        self.mass.unwrap_or(DEFAULT_CHASSIS_MASS)
    }
    pub fn cart_mass(&self) -> f64 {
        self.cart_mass.unwrap_or(DEFAULT_CART_MASS)
    }
    pub fn boom_length(&self) -> f64 {
        self.boom_length.unwrap_or(DEFAULT_BOOM_LENGTH)
    }
    /// Scooter: the least friction coefficient of its wheels.
    pub fn least_wheel_mu(&self) -> f64 {
        self.wheels
            .as_ref()
            .map(|w| w.iter().map(|w| w.mu).fold(f64::INFINITY, f64::min))
            .unwrap_or(DEFAULT_MU)
    }
    pub fn gravity(&self) -> f64 {
        self.gravity.unwrap_or(DEFAULT_GRAVITY)
    }
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelWheelSpec {
    pub x: Option<f64>,
    pub y: Option<f64>,
    /// The offset the controller believes the sensor has (subtracted), rad.
    pub steering_offset: Option<f64>,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    pub rho: Option<f64>,
    pub pivot: Option<[f64; 2]>,
    pub wheels: Option<Vec<ModelWheelSpec>>,
    /// Jib: the CVT steering offset the controller believes (subtracted), rad.
    pub cvt_offset: Option<f64>,
    /// Serial arm: the links and advantages the controller believes, by index.
    pub joints: Option<Vec<ModelJointSpec>>,
    pub cvts: Option<Vec<ModelCvtSpec>>,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Turn {
    #[default]
    Ccw,
    Cw,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// A straight line through `point` along `direction` (task units).
    Line {
        point: Vec<f64>,
        direction: Vec<f64>,
    },
    /// A circle in the plane (for Scooter: at constant heading `theta`).
    Circle {
        center: [f64; 2],
        radius: f64,
        #[serde(default)]
        start_angle: f64,
        #[serde(default)]
        theta: f64,
        #[serde(default)]
        turn: Turn,
    },
    /// Scooter: the (x, y, theta) helix; theta climbs `pitch` rad per rad of circle.
    Helix {
        center: [f64; 2],
        radius: f64,
        pitch: f64,
        #[serde(default)]
        start_angle: f64,
        /// The climbing third coordinate at the start: Scooter's heading theta, a
        /// SCARA arm's height z.
        start_theta: f64,
        #[serde(default)]
        turn: Turn,
        /// A SCARA arm's heading, held while the helix climbs in z.
        #[serde(default)]
        theta: f64,
    },
    /// A C2 spline through waypoints, reparameterised by arclength.
    Waypoints {
        points: Vec<Vec<f64>>,
        /// A loop: the spline returns to the first point, C2 across the wrap.
        #[serde(default)]
        closed: bool,
    },
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Double pole at -lambda per unit pathlength (K_p = lambda^2, K_d = 2 lambda).
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// Full diagonal gains, overriding lambda when both are given.
    pub kp: Option<Vec<f64>>,
    pub kd: Option<Vec<f64>>,
    /// Heading loop gain, 1/s.
    #[serde(default = "default_heading_gain")]
    pub heading_gain: f64,
    /// |T . T_p| below which the law is reported singular.
    #[serde(default = "default_min_alignment")]
    pub min_alignment: f64,
    /// The supervisor's fault detection (physics plant).
    #[serde(default)]
    pub supervisor: SupervisorSpec,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSpec {
    /// Largest CVT disagreement accepted (smallest singular value of the rows).
    #[serde(default = "default_disagreement_limit")]
    pub disagreement_limit: f64,
    /// Largest drift between a servo's motion and its commands, rad.
    #[serde(default = "default_follow_limit")]
    pub follow_limit: f64,
    /// A one-step jump of the configuration reading that holds at once, task units.
    #[serde(default = "default_jump_limit")]
    pub jump_limit: f64,
    /// How long a suspect reading must persist before holding, s.
    #[serde(default = "default_confirm_time")]
    pub confirm_time: f64,
    /// How long readings must be sound before resuming, s.
    #[serde(default = "default_clear_time")]
    pub clear_time: f64,
}

fn default_disagreement_limit() -> f64 {
    2e-3
}
fn default_follow_limit() -> f64 {
    0.02
}
fn default_jump_limit() -> f64 {
    0.05
}
fn default_confirm_time() -> f64 {
    0.02
}
fn default_clear_time() -> f64 {
    0.1
}

impl Default for SupervisorSpec {
    fn default() -> Self {
        SupervisorSpec {
            disagreement_limit: default_disagreement_limit(),
            follow_limit: default_follow_limit(),
            jump_limit: default_jump_limit(),
            confirm_time: default_confirm_time(),
            clear_time: default_clear_time(),
        }
    }
}

fn default_lambda() -> f64 {
    2.0
}
/// With the default 200 rad/s servo this closes a well-damped loop (damping ratio
/// 0.7) and keeps Scooter's wheels within 3e-5 of one centre of rotation.
fn default_heading_gain() -> f64 {
    100.0
}
fn default_min_alignment() -> f64 {
    1e-3
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec {
            lambda: default_lambda(),
            kp: None,
            kd: None,
            heading_gain: default_heading_gain(),
            min_alignment: default_min_alignment(),
            supervisor: SupervisorSpec::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum OperatorSpec {
    /// The human sets the speed along the allowed direction: `speed` constant, or a
    /// piecewise-linear `profile` of `[t, speed]` knots (s, task units per s). On the
    /// physics plant a force controller with `gain` (N per m/s) follows it.
    Speed {
        speed: Option<f64>,
        profile: Option<Vec<[f64; 2]>>,
        gain: Option<f64>,
    },
    /// Keyframed forces at the handle: `keys = [[t, fx, fy, tz], ...]` (N, N m).
    Script {
        keys: Vec<Vec<f64>>,
        #[serde(default)]
        frame: FrameSpec,
        #[serde(default)]
        interpolation: Interpolation,
    },
    /// A recorded force log, CSV `t,fx,fy[,tz]` (path relative to the world file).
    Replay { file: String },
    /// A spring-damper pull of the handle toward `goal` [x, y].
    Goal {
        goal: [f64; 2],
        stiffness: f64,
        damping: f64,
    },
    /// A person who reacts (docs/theory.md section 12): the arm's impedance pulling the
    /// handle along minimum-jerk reaches through `targets`.
    Human(HumanSpec),
}

/// A person who reacts; defaults from the literature (docs/worlds.md).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HumanSpec {
    pub targets: Vec<TargetSpec>,
    /// Arm stiffness at no force, N/m.
    #[serde(default = "default_arm_stiffness")]
    pub stiffness: f64,
    /// Growth of the stiffness with the force, `K = K0 + alpha |F|`, 1/m.
    #[serde(default)]
    pub stiffness_growth: f64,
    /// Arm damping, N s/m.
    #[serde(default = "default_arm_damping")]
    pub damping: f64,
    /// The grip's resistance to turning the handle (Scooter), N m/rad, N m s/rad.
    #[serde(default = "default_heading_stiffness")]
    pub heading_stiffness: f64,
    #[serde(default = "default_heading_damping")]
    pub heading_damping: f64,
    /// The hand's mass moving with the handle, kg.
    #[serde(default = "default_hand_mass")]
    pub hand_mass: f64,
    /// The largest force the person gives, N.
    #[serde(default = "default_max_force")]
    pub max_force: f64,
    /// Reaction delay, s.
    #[serde(default)]
    pub delay: f64,
    /// How close the handle comes to a target to have reached it, m.
    #[serde(default = "default_reach_tolerance")]
    pub reach_tolerance: f64,
}

/// One target: `to = [x, y]` or `[x, y, heading]`, reached in `duration` s or at
/// a peak `speed` (m/s), setting off `after` s from the end of the previous reach
/// (negative: the reaches overlap).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub to: Vec<f64>,
    pub duration: Option<f64>,
    pub speed: Option<f64>,
    #[serde(default)]
    pub after: f64,
}

pub fn default_arm_stiffness() -> f64 {
    400.0
}
pub fn default_arm_damping() -> f64 {
    20.0
}
pub fn default_heading_stiffness() -> f64 {
    10.0
}
pub fn default_heading_damping() -> f64 {
    1.0
}
pub fn default_hand_mass() -> f64 {
    1.5
}
pub fn default_max_force() -> f64 {
    200.0
}
pub fn default_reach_tolerance() -> f64 {
    0.02
}

impl OperatorSpec {
    /// A speed operator's top speed (the largest magnitude of its speed or
    /// profile), task units/s; `None` for a force operator.
    pub fn top_speed(&self) -> Option<f64> {
        match self {
            OperatorSpec::Speed { speed, profile, .. } => speed.map(f64::abs).or_else(|| {
                profile
                    .as_ref()
                    .map(|p| p.iter().map(|k| k[1].abs()).fold(0.0, f64::max))
            }),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrameSpec {
    #[default]
    World,
    Body,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    #[default]
    Linear,
    Step,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    Kinematic,
    Physics,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Default: physics where the cobot has a physics model, else kinematic.
    pub plant: Option<PlantKind>,
    /// Physics substeps per control step, 1 (the default) to 1000.
    #[serde(default)]
    pub substeps: Count<1, 1000>,
    /// Control delay, whole steps (0, the default, to 10000): the controller
    /// sees readings this old (on either plant).
    #[serde(default)]
    pub delay: Count<0, 10_000>,
    /// Step, s.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated time, s.
    #[serde(default = "default_duration")]
    pub duration: f64,
    #[serde(default)]
    pub seed: u64,
    /// Log every n-th step (1, the default, or more).
    #[serde(default)]
    pub log_every: Count<1, { u64::MAX }>,
}

fn default_dt() -> f64 {
    1e-3
}
fn default_duration() -> f64 {
    10.0
}

impl Default for SimSpec {
    fn default() -> Self {
        SimSpec {
            plant: None,
            substeps: Count::default(),
            delay: Count::default(),
            dt: default_dt(),
            duration: default_duration(),
            seed: 0,
            log_every: Count::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Configuration R(0) in task coordinates (a serial arm: by default where its
    /// joints' `start` put the end effector).
    #[serde(default)]
    pub config: Vec<f64>,
    /// Initial direction of motion (task space; steering is set to realise it) ...
    pub direction: Option<Vec<f64>>,
    /// ... or the initial steering angles, rad.
    pub steering: Option<Vec<f64>>,
    /// Initial reference pathlength; default: the closest point of the path.
    pub sp: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// |dR| below which the run counts as settled, task units.
    #[serde(default = "default_settle")]
    pub settle_tolerance: f64,
}

fn default_settle() -> f64 {
    1e-3
}

impl Default for MetricsSpec {
    fn default() -> Self {
        MetricsSpec {
            settle_tolerance: default_settle(),
        }
    }
}

/// A payload (physics plant); see docs/worlds.md, "Payloads".
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadFileSpec {
    pub kind: PayloadKindSpec,
    /// kg.
    pub mass: f64,
    /// Suspended: the rope's length from the cart, m.
    pub rope: Option<f64>,
    /// Suspended: the rope's tilt at the start, rad, toward this horizontal
    /// direction (its length is the angle from the vertical; default [0, 0]).
    pub swing: Option<[f64; 2]>,
    /// Box: its centre on the deck in the chassis frame, m (default [0, 0]).
    pub offset: Option<[f64; 2]>,
    /// Box: half extents, m (default [0.15, 0.15, 0.1]).
    pub half_extents: Option<[f64; 3]>,
    /// Box: friction against the deck (default 0.8).
    pub mu: Option<f64>,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PayloadKindSpec {
    Suspended,
    Box,
}

pub const DEFAULT_PAYLOAD_HALF_EXTENTS: [f64; 3] = [0.15, 0.15, 0.1];

/// One real obstacle (physics plant): a rapier body the cobot collides with.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub shape: ObstacleShapeSpec,
    /// Box: half extents along its own axes, m.
    pub half_extents: Option<[f64; 2]>,
    /// Ball, cylinder: radius, m.
    pub radius: Option<f64>,
    /// Polygon: convex, its vertices [x, y] in its own frame, m.
    pub vertices: Option<Vec<[f64; 2]>>,
    /// Where its frame is, m, and its rotation, rad.
    pub center: [f64; 2],
    #[serde(default)]
    pub angle: f64,
    /// Extent in height, centred on the cobot's floor plane, m.
    #[serde(default = "default_obstacle_height")]
    pub height: f64,
    /// kg; absent: fixed. With a mass it slides and turns in the floor plane when
    /// the cobot pushes it.
    pub mass: Option<f64>,
    /// Coulomb friction between the obstacle and the cobot (default 0: frictionless).
    #[serde(default)]
    pub mu: f64,
    /// An obstacle that moves (with a mass): Coulomb friction against the floor.
    #[serde(default = "default_floor_mu")]
    pub floor_mu: f64,
}

pub const DEFAULT_FLOOR_MU: f64 = 0.3;

fn default_floor_mu() -> f64 {
    DEFAULT_FLOOR_MU
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleShapeSpec {
    Box,
    Ball,
    Cylinder,
    Polygon,
}

fn default_obstacle_height() -> f64 {
    1.0
}

/// A whole number that must lie from `MIN` to `MAX`. Any whole number the
/// file can hold is read, so that the range is checked with the file's other
/// values' problems, all at once; what is not a whole number is refused as it
/// is read, with the range in the file's words ("a whole number from 1 to
/// 1000").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct Count<const MIN: u64, const MAX: u64>(i64);

impl<const MIN: u64, const MAX: u64> Count<MIN, MAX> {
    /// Why the number is out of range, if it is.
    pub fn problem(self) -> Option<String> {
        let n = self.0;
        let inside = u64::try_from(n).is_ok_and(|n| (MIN..=MAX).contains(&n));
        (!inside).then(|| {
            if MAX == u64::MAX {
                format!("must be at least {MIN} (got {n})")
            } else {
                format!("must be between {MIN} and {MAX} (got {n})")
            }
        })
    }

    /// The number, brought into the range (the checks have said so where it
    /// was not).
    pub fn get(self) -> u64 {
        u64::try_from(self.0).unwrap_or(0).clamp(MIN, MAX)
    }
}

/// The least the range allows.
impl<const MIN: u64, const MAX: u64> Default for Count<MIN, MAX> {
    fn default() -> Self {
        Count(MIN as i64)
    }
}

impl<'de, const MIN: u64, const MAX: u64> Deserialize<'de> for Count<MIN, MAX> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<const MIN: u64, const MAX: u64>;
        impl<const MIN: u64, const MAX: u64> serde::de::Visitor<'_> for Visit<MIN, MAX> {
            type Value = Count<MIN, MAX>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                if MAX == u64::MAX {
                    write!(f, "a whole number, {MIN} or more")
                } else {
                    write!(f, "a whole number from {MIN} to {MAX}")
                }
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Self::Value, E> {
                Ok(Count(n))
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Self::Value, E> {
                i64::try_from(n)
                    .map(Count)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(n), &self))
            }
        }
        d.deserialize_i64(Visit::<MIN, MAX>)
    }
}
