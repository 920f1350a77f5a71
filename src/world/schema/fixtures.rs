//! The `[fixtures]` table: free mode, walls and guides.

use super::PathSpec;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FixturesSpec {
    /// Double pole, 1/m, of the wall and guide followers (each may set its own).
    #[serde(default = "default_fixture_lambda")]
    pub lambda: f64,
    /// Time constant of the low-pass filter on the sensed handle force that every
    /// fixture decision and free mode use, s (0: unfiltered).
    #[serde(default = "default_force_filter")]
    pub force_filter: f64,
    #[serde(default)]
    pub free: FreeSpec,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub guides: Vec<GuideSpec>,
    /// The fixture set switched off or on at given times, in time order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub switches: Vec<SwitchSpec>,
}

/// The fixture set switched off (free motion) or on at a time.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SwitchSpec {
    /// When, s: the first step at or after it decides with the fixtures so.
    pub at: f64,
    /// Whether walls and guides act from then on.
    pub on: bool,
}

fn default_fixture_lambda() -> f64 {
    20.0
}
fn default_force_filter() -> f64 {
    0.01
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FreeSpec {
    /// Apparent mass, kg; default the plant's (Scooter's chassis, the jib's cart).
    pub mass: Option<f64>,
    /// Scooter: apparent rotational inertia about the reference point, kg m^2;
    /// default the chassis's.
    pub inertia: Option<f64>,
    /// Speed below which the cobot counts as at rest, m/s.
    #[serde(default = "default_rest_speed")]
    pub rest_speed: f64,
    /// Largest turning rate of the allowed direction, rad/s.
    #[serde(default = "default_max_turn_rate")]
    pub max_turn_rate: f64,
}

fn default_rest_speed() -> f64 {
    0.02
}
fn default_max_turn_rate() -> f64 {
    10.0
}

impl Default for FreeSpec {
    fn default() -> Self {
        FreeSpec {
            mass: None,
            inertia: None,
            rest_speed: default_rest_speed(),
            max_turn_rate: default_max_turn_rate(),
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShapeSpec {
    Polygon,
    Circle,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ForbidSpec {
    /// The shape is an obstacle.
    #[default]
    Inside,
    /// The shape is the workspace.
    Outside,
}

/// A virtual wall: the boundary of a region of the floor.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// "polygon" or "circle"; absent with `around`.
    pub shape: Option<ShapeSpec>,
    /// A wall around this obstacle (its index in `[[obstacles]]`): its outline grown
    /// by `margin`, forbidding the inside.
    pub around: Option<usize>,
    /// With `around`: how far outside the obstacle the wall stands, m.
    pub margin: Option<f64>,
    /// Polygon: its vertices [x, y], m (either orientation, simple).
    pub vertices: Option<Vec<[f64; 2]>>,
    /// Polygon: the radius its corners are rounded to, m.
    #[serde(default = "default_corner_radius")]
    pub corner_radius: f64,
    /// Circle: centre [x, y] and radius, m.
    pub center: Option<[f64; 2]>,
    pub radius: Option<f64>,
    /// Which side is forbidden: "inside" (an obstacle) or "outside" (a workspace).
    #[serde(default)]
    pub forbid: ForbidSpec,
    /// Scooter: the guarded point in the chassis frame, m (default the reference
    /// point) ...
    pub point: Option<[f64; 2]>,
    /// ... or several ...
    pub points: Option<Vec<[f64; 2]>>,
    /// ... or the chassis outline: the corners of the wheel triangle.
    #[serde(default)]
    pub outline: bool,
    /// Handle force into the allowed side that releases the wall, N.
    #[serde(default = "default_release_force")]
    pub release_force: f64,
    pub lambda: Option<f64>,
    /// Largest sideways acceleration the wall asks for, m/s^2 (keep it below the
    /// grip, mu g): at speed the wall engages earlier and softer.
    #[serde(default = "default_max_accel")]
    pub max_accel: f64,
}

fn default_max_accel() -> f64 {
    3.0
}

fn default_corner_radius() -> f64 {
    0.05
}
fn default_release_force() -> f64 {
    1.0
}

/// A guide path that captures the cobot.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GuideSpec {
    pub path: PathSpec,
    /// Distance to the path within which it captures, task units.
    #[serde(default = "default_capture_radius")]
    pub capture_radius: f64,
    /// Largest angle between the motion and the path that captures, degrees.
    #[serde(default = "default_capture_angle")]
    pub capture_angle: f64,
    /// Force across the path that breaks away, N; omitted: a two-sided guide that holds.
    pub release_force: Option<f64>,
    pub lambda: Option<f64>,
}

fn default_capture_radius() -> f64 {
    0.05
}
fn default_capture_angle() -> f64 {
    30.0
}
