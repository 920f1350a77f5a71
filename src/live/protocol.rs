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

/// Reads one message; `Err` names what is wrong with it.
pub fn parse(text: &str) -> Result<Message, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let obj = v.as_object().ok_or("not an object")?;
    let kind = obj.get("type").and_then(|t| t.as_str()).ok_or("no type")?;
    let num = |k: &str| -> Result<f64, String> {
        obj.get(k)
            .and_then(|x| x.as_f64())
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{kind}: `{k}` must be a finite number"))
    };
    let flag = |k: &str| -> Result<bool, String> {
        obj.get(k)
            .and_then(|x| x.as_bool())
            .ok_or_else(|| format!("{kind}: `{k}` must be true or false"))
    };
    Ok(match kind {
        "drag" => {
            let (x, y) = (num("x")?, num("y")?);
            if x.abs() > FAR || y.abs() > FAR {
                return Err(format!("drag: ({x}, {y}) is further than {FAR} m"));
            }
            Message::Drag { x, y }
        }
        "release" => Message::Release,
        "keys" => {
            let (x, y) = (num("x")?, num("y")?);
            if x.abs() > 1.0 || y.abs() > 1.0 {
                return Err(format!("keys: ({x}, {y}) is outside -1..1"));
            }
            Message::Keys { x, y }
        }
        "pause" => Message::Pause(flag("on")?),
        "fixtures" => Message::Fixtures(flag("on")?),
        "rate" => {
            let r = num("value")?;
            if !(0.1..=1.0).contains(&r) {
                return Err(format!("rate: {r} is outside 0.1..1"));
            }
            Message::Rate(r)
        }
        "reset" => Message::Reset,
        "take" => Message::Take,
        other => return Err(format!("unknown type `{other}`")),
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
        for bad in [
            "",
            "[]",
            "{}",
            r#"{"type":"drag","x":1}"#,
            r#"{"type":"drag","x":"1","y":0}"#,
            r#"{"type":"drag","x":1e300,"y":0}"#,
            r#"{"type":"drag","x":1e999,"y":0}"#,
            r#"{"type":"keys","x":2,"y":0}"#,
            r#"{"type":"rate","value":5}"#,
            r#"{"type":"pause","on":1}"#,
            r#"{"type":"fly"}"#,
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
