//! What the page and the session say to each other, as JSON text messages.
//!
//! The page sends `{"type": ...}` objects: `drag` (the pointer at `x`, `y`,
//! metres in the floor plane), `release`, `keys` (the arrow keys held, `x` and
//! `y` in -1..1), `pause` and `fixtures` (`on`), `rate` (`value`, 0.1 to 1),
//! `reset`, `take` (this page drives). Everything else is refused and counted.
//! The session sends `hello` (the page's id and the scene) once, then `state`
//! about 60 times a second.

use crate::session::{Layout, Pose};
use serde::Serialize;

/// A message from a page, checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    Drag { x: f64, y: f64 },
    Release,
    Keys { x: f64, y: f64 },
    Pause(bool),
    Fixtures(bool),
    Rate(f64),
    Reset,
    Take,
}

/// How far from the origin a pointer may be, m: past it a position is absurd.
const FAR: f64 = 1e4;

/// What is wrong with a page's message.
#[derive(Clone, Debug, PartialEq)]
pub enum ProtocolError {
    /// Not JSON (the parser's words).
    NotJson(String),
    /// JSON, but not an object.
    NotAnObject,
    /// An object with no `type` string.
    NoType,
    /// A `type` no page sends.
    UnknownType(String),
    /// Field `field` of a `kind` message is missing or not a finite number.
    NotANumber { kind: String, field: &'static str },
    /// Field `field` of a `kind` message is missing or not true or false.
    NotAFlag { kind: String, field: &'static str },
    /// A pointer further than [`FAR`] from the origin.
    TooFar { x: f64, y: f64 },
    /// Arrow keys outside -1..1.
    KeysOutside { x: f64, y: f64 },
    /// A rate outside 0.1..1.
    RateOutside(f64),
}

impl std::fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProtocolError::NotJson(e) => f.write_str(e),
            ProtocolError::NotAnObject => f.write_str("not an object"),
            ProtocolError::NoType => f.write_str("no type"),
            ProtocolError::UnknownType(t) => write!(f, "unknown type `{t}`"),
            ProtocolError::NotANumber { kind, field } => {
                write!(f, "{kind}: `{field}` must be a finite number")
            }
            ProtocolError::NotAFlag { kind, field } => {
                write!(f, "{kind}: `{field}` must be true or false")
            }
            ProtocolError::TooFar { x, y } => {
                write!(f, "drag: ({x}, {y}) is further than {FAR} m")
            }
            ProtocolError::KeysOutside { x, y } => write!(f, "keys: ({x}, {y}) is outside -1..1"),
            ProtocolError::RateOutside(r) => write!(f, "rate: {r} is outside 0.1..1"),
        }
    }
}

impl std::error::Error for ProtocolError {}

/// Reads one message; `Err` names what is wrong with it.
pub fn parse(text: &str) -> Result<Message, ProtocolError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| ProtocolError::NotJson(e.to_string()))?;
    let obj = v.as_object().ok_or(ProtocolError::NotAnObject)?;
    let kind = obj
        .get("type")
        .and_then(|t| t.as_str())
        .ok_or(ProtocolError::NoType)?;
    let num = |field: &'static str| {
        obj.get(field)
            .and_then(|x| x.as_f64())
            .filter(|x| x.is_finite())
            .ok_or_else(|| ProtocolError::NotANumber {
                kind: kind.to_string(),
                field,
            })
    };
    let flag = |field: &'static str| {
        obj.get(field)
            .and_then(|x| x.as_bool())
            .ok_or_else(|| ProtocolError::NotAFlag {
                kind: kind.to_string(),
                field,
            })
    };
    Ok(match kind {
        "drag" => {
            let (x, y) = (num("x")?, num("y")?);
            if x.abs() > FAR || y.abs() > FAR {
                return Err(ProtocolError::TooFar { x, y });
            }
            Message::Drag { x, y }
        }
        "release" => Message::Release,
        "keys" => {
            let (x, y) = (num("x")?, num("y")?);
            if x.abs() > 1.0 || y.abs() > 1.0 {
                return Err(ProtocolError::KeysOutside { x, y });
            }
            Message::Keys { x, y }
        }
        "pause" => Message::Pause(flag("on")?),
        "fixtures" => Message::Fixtures(flag("on")?),
        "rate" => {
            let r = num("value")?;
            if !(0.1..=1.0).contains(&r) {
                return Err(ProtocolError::RateOutside(r));
            }
            Message::Rate(r)
        }
        "reset" => Message::Reset,
        "take" => Message::Take,
        other => return Err(ProtocolError::UnknownType(other.to_string())),
    })
}

/// What the session counted of its clients and their messages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    pub clients: u64,
    /// Connections refused: a missing or wrong token, a foreign Origin, too
    /// many clients.
    pub refused: u64,
    /// Messages refused, in all, and by why: not a message of the page's (or a
    /// value out of range), binary, over the size allowed, a broken frame.
    pub bad: u64,
    pub malformed: u64,
    pub binary: u64,
    pub oversized: u64,
    pub protocol: u64,
    /// Messages past a page's rate, dropped (not in `bad`).
    pub flood: u64,
    /// Inputs from pages that watch, not drive (and a resume of a failed run).
    pub ignored: u64,
    /// Messages the loop's queue had no room for.
    pub dropped: u64,
}

impl Stats {
    pub fn count_bad(&mut self, why: super::server::Bad) {
        use super::server::Bad;
        self.bad += 1;
        match why {
            Bad::Malformed => self.malformed += 1,
            Bad::Binary => self.binary += 1,
            Bad::Oversized => self.oversized += 1,
            Bad::Protocol => self.protocol += 1,
        }
    }
}

#[derive(Serialize)]
struct Scene<'a> {
    world: &'a str,
    cobot: &'a str,
    coordinates: &'a [&'static str],
    dt: f64,
    #[serde(flatten)]
    scene: &'a crate::session::Scene,
    hand: super::Hand,
    switchable: bool,
}

/// The scene message's body: the fixed drawing, the hand's settings.
pub fn scene(layout: &Layout, world: &str, hand: &super::Hand, switchable: bool) -> String {
    serde_json::to_string(&Scene {
        world,
        cobot: layout.cobot,
        coordinates: &layout.coordinates,
        dt: layout.dt,
        scene: &layout.scene,
        hand: *hand,
        switchable,
    })
    .unwrap_or_else(|_| "null".into())
}

/// A state message: the pose and what the session is doing. Values that are
/// not finite (a payload the cobot does not carry) go out as `null`.
#[derive(Serialize)]
pub struct State<'a> {
    #[serde(rename = "type")]
    pub kind: &'static str,
    #[serde(flatten)]
    pub pose: &'a Pose,
    pub pointer: Option<[f64; 2]>,
    /// The hand's force on the handle, N.
    pub push: [f64; 2],
    pub paused: bool,
    /// Time's rate the loop runs at, and the rate asked for.
    pub rate: f64,
    pub asked_rate: f64,
    pub fixtures: bool,
    pub switchable: bool,
    pub segment: u64,
    pub driver: Option<u64>,
    pub lag: f64,
    pub slowed: Option<&'a str>,
    pub error: Option<&'a str>,
    pub bad: u64,
}

impl State<'_> {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_checked_field_by_field() {
        assert_eq!(
            parse(r#"{"type":"drag","x":1.5,"y":-0.25}"#),
            Ok(Message::Drag { x: 1.5, y: -0.25 })
        );
        assert_eq!(parse(r#"{"type":"release"}"#), Ok(Message::Release));
        assert_eq!(
            parse(r#"{"type":"fixtures","on":false}"#),
            Ok(Message::Fixtures(false))
        );
        assert_eq!(
            parse(r#"{"type":"rate","value":0.5}"#),
            Ok(Message::Rate(0.5))
        );
        let number = |kind: &str, field| ProtocolError::NotANumber {
            kind: kind.into(),
            field,
        };
        for (bad, why) in [
            ("[]", ProtocolError::NotAnObject),
            ("{}", ProtocolError::NoType),
            (r#"{"type":"drag","x":1}"#, number("drag", "y")),
            (r#"{"type":"drag","x":"1","y":0}"#, number("drag", "x")),
            (
                r#"{"type":"drag","x":1e300,"y":0}"#,
                ProtocolError::TooFar { x: 1e300, y: 0.0 },
            ),
            (
                r#"{"type":"keys","x":2,"y":0}"#,
                ProtocolError::KeysOutside { x: 2.0, y: 0.0 },
            ),
            (
                r#"{"type":"rate","value":5}"#,
                ProtocolError::RateOutside(5.0),
            ),
            (
                r#"{"type":"pause","on":1}"#,
                ProtocolError::NotAFlag {
                    kind: "pause".into(),
                    field: "on",
                },
            ),
            (
                r#"{"type":"fly"}"#,
                ProtocolError::UnknownType("fly".into()),
            ),
        ] {
            assert_eq!(parse(bad), Err(why), "{bad}");
        }
        // Not JSON: an empty text, a number past f64's range.
        for bad in ["", r#"{"type":"drag","x":1e999,"y":0}"#] {
            assert!(
                matches!(parse(bad), Err(ProtocolError::NotJson(_))),
                "{bad}"
            );
        }
        assert_eq!(
            number("drag", "x").to_string(),
            "drag: `x` must be a finite number"
        );
    }
}
