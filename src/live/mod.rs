//! A live session: a person pushes the simulated cobot with the mouse, in a
//! browser page the session serves on `127.0.0.1`, paced to the wall clock.
//!
//! The loop is the operator block of the diagram played by a person: each
//! control period the hand's force is a spring and damper from the pointer to
//! the handle, `F = K (pointer - handle) - B v_handle`, capped at `F_max` (with
//! the arrow keys' fixed push added), sent to the one stepper as the person's
//! hand force. Every force sent is written to a force log in the replay format,
//! beside a world file that is the session's world with its operator replaced by
//! that log: `cobot run` of it gives the session's rows again (docs/live.md).

mod protocol;
pub mod server;

use crate::session::{FlatCommand, Outputs, Pose, Session};
use crate::world::World;
use protocol::{Message, Stats};
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How a live session runs: the hand's spring, the pacing, its outputs.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// Where the page is served (port 0: one the system picks).
    pub addr: SocketAddr,
    /// The hand's spring stiffness, N/m, damping, N s/m, and force cap, N;
    /// `None`: the world's person's, or a person's arm from the literature.
    pub stiffness: Option<f64>,
    pub damping: Option<f64>,
    pub max_force: Option<f64>,
    /// The arrow keys' push, N.
    pub key_force: f64,
    /// Time's rate at the start (0.1 to 1).
    pub rate: f64,
    /// End after this much simulated time, s (`None`: when stopped).
    pub duration: Option<f64>,
    /// The force logs' and replay worlds' name: `PREFIX.force.csv` and
    /// `PREFIX.toml`, later segments `PREFIX-1...`.
    pub prefix: PathBuf,
    /// The CSV and recording, as `cobot run` writes them (one per segment).
    pub outputs: Outputs,
    pub seed: Option<u64>,
}

/// The hand's spring, damper and cap, and the keys' push.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Hand {
    pub stiffness: f64,
    pub damping: f64,
    pub max_force: f64,
    pub key_force: f64,
}

impl Hand {
    /// The force on the handle at `handle` moving at `velocity`, from the
    /// pointer (when dragging) and the keys held (`[-1, 1]` each way), capped.
    pub fn force(
        &self,
        pointer: Option<[f64; 2]>,
        keys: [f64; 2],
        handle: [f64; 2],
        velocity: [f64; 2],
    ) -> [f64; 2] {
        let mut f = [0.0; 2];
        if let Some(p) = pointer {
            for i in 0..2 {
                f[i] = self.stiffness * (p[i] - handle[i]) - self.damping * velocity[i];
            }
        }
        for i in 0..2 {
            f[i] += self.key_force * keys[i].clamp(-1.0, 1.0);
        }
        let norm = f[0].hypot(f[1]);
        if norm > self.max_force {
            let k = self.max_force / norm;
            f = [f[0] * k, f[1] * k];
        }
        f
    }
}

/// How the loop kept to the clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Pacing {
    /// Frames (state updates, about 60 a second) and those sent late: the
    /// simulation more than a frame behind the clock when it went out.
    pub frames: u64,
    pub late_frames: u64,
    /// The largest lag behind the clock, s of wall time.
    pub max_lag: f64,
    /// Simulated time and the wall time it took while running (not paused), s.
    pub simulated: f64,
    pub wall: f64,
    /// Times the loop could not keep up and slowed time, and times it fell
    /// more than half a second behind (a stall) and restarted the clock.
    pub slowed: u64,
    pub stalls: u64,
}

/// One segment (from a start or reset to the next): its files and length.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Segment {
    pub index: u64,
    pub log: PathBuf,
    pub world: PathBuf,
    /// Simulated time, s.
    pub duration: f64,
    /// The fixture switches the person made, `(at, on)`.
    pub switches: Vec<(f64, bool)>,
    /// Why the run stopped early, if it did.
    pub failed: Option<String>,
    /// The CSV and recording kept under `.partial` names.
    pub kept: Vec<PathBuf>,
}

/// What a live session did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    pub segments: Vec<Segment>,
    pub pacing: Pacing,
    pub stats: Stats,
}

/// Why a live session could not start.
#[derive(Debug)]
pub enum LiveError {
    /// The world or an option is not one a live session can run (exit 2).
    Setup(String),
    /// Writing a log or world failed.
    Io(String),
}

impl std::fmt::Display for LiveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LiveError::Setup(m) | LiveError::Io(m) => f.write_str(m),
        }
    }
}

/// The steps a session without `--duration` may take: at a millisecond's
/// control period, six days, longer than anyone pushes (and half the most a
/// world may ask for).
const UNBOUNDED_STEPS: f64 = 5e8;

/// The loop's own time keeping: when the next state goes out, the lag since
/// the last, the time paused, and how busy stepping kept it over the last
/// second.
struct Clock {
    started: Instant,
    last: Instant,
    paused_for: f64,
    next_frame: Instant,
    frame_lag: f64,
    window_start: Instant,
    busy: f64,
    /// The furthest behind the loop was over the window (before any restart
    /// of the clock).
    worst: f64,
}

impl Clock {
    fn new() -> Clock {
        let now = Instant::now();
        Clock {
            started: now,
            last: now,
            paused_for: 0.0,
            next_frame: now,
            frame_lag: 0.0,
            window_start: now,
            busy: 0.0,
            worst: 0.0,
        }
    }

    /// A state goes out at `now`: counted, late or not, and the next one due.
    fn frame(&mut self, pacing: &mut Pacing, now: Instant) {
        pacing.frames += 1;
        if self.frame_lag > FRAME.as_secs_f64() {
            pacing.late_frames += 1;
        }
        self.next_frame += FRAME;
        if self.next_frame < now {
            self.next_frame = now + FRAME;
        }
    }
}

/// A state update about 60 times a second.
const FRAME: Duration = Duration::from_micros(16_667);
/// How often the loop wakes to step what is due and read the clients.
const TICK: Duration = Duration::from_millis(2);
/// Behind the clock by more than this, s, the clock is restarted where the
/// simulation is (after a stall: the steps are all taken, late).
const MAX_BEHIND: f64 = 0.5;

/// The world a live session runs: `world` on the physics plant with a person
/// who pushes nothing of their own (the live hand's force replaces it each
/// step, as the replay's log does).
pub fn session_world(world: &World, duration: Option<f64>) -> Result<World, LiveError> {
    // The world itself on the physics plant first: its problems name its lines.
    let mut set = world.overrides.clone();
    set.push((crate::world::PLANT_KEY.into(), "\"physics\"".into()));
    World::from_text(&world.file, &world.text, &set).map_err(|mut e| {
        // The session set the plant, not the person: a problem of it is the
        // world's own.
        let user_set = world
            .overrides
            .iter()
            .any(|(k, _)| k == crate::world::PLANT_KEY);
        for p in e.problems.iter_mut() {
            if !user_set && p.set_by.as_deref() == Some(crate::world::PLANT_KEY) {
                p.set_by = None;
            }
        }
        LiveError::Setup(format!(
            "a live session runs the physics plant, and this world cannot:\n{e}"
        ))
    })?;
    let mut doc = world
        .document()
        .ok_or_else(|| LiveError::Setup(format!("{}: cannot be read again", world.file)))?;
    let mut operator = toml::Table::new();
    operator.insert("kind".into(), "script".into());
    operator.insert(
        "keys".into(),
        toml::Value::Array(vec![toml::Value::Array(vec![
            0.0.into(),
            0.0.into(),
            0.0.into(),
        ])]),
    );
    doc.insert("operator".into(), toml::Value::Table(operator));
    let sim = sim_table(&mut doc);
    sim.insert("plant".into(), "physics".into());
    // A session lasts as long as the person pushes (each segment ends where
    // they stop it), not the world's duration.
    let unbounded = UNBOUNDED_STEPS * world.spec.sim.dt;
    sim.insert("duration".into(), duration.unwrap_or(unbounded).into());
    let text = toml::to_string(&doc).map_err(|e| LiveError::Setup(e.to_string()))?;
    World::from_text(&world.file, &text, &[])
        .map_err(|e| LiveError::Setup(format!("the live person in place of the world's: {e}")))
}

/// A table's number `key`, written as an integer or a float (NaN if neither).
fn number(v: &toml::Value, key: &str) -> f64 {
    match v.get(key) {
        Some(toml::Value::Float(x)) => *x,
        Some(toml::Value::Integer(i)) => *i as f64,
        _ => f64::NAN,
    }
}

fn sim_table(doc: &mut toml::Table) -> &mut toml::Table {
    let sim = doc
        .entry("sim")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !sim.is_table() {
        *sim = toml::Value::Table(toml::Table::new());
    }
    sim.as_table_mut().expect("a table")
}

/// The replay world of a segment: the session's world, its operator the log
/// `log_name` (beside it), its duration the segment's, its seed the session's,
/// and the person's fixture switches added to the world's own.
pub fn replay_world(
    world: &World,
    log_name: &str,
    duration: f64,
    seed: u64,
    switches: &[(f64, bool)],
) -> Result<String, LiveError> {
    let mut doc = world
        .document()
        .ok_or_else(|| LiveError::Io(format!("{}: cannot be read again", world.file)))?;
    let description = doc
        .get("description")
        .and_then(|d| d.as_str())
        .unwrap_or("")
        .to_string();
    doc.insert(
        "description".into(),
        format!("A live session's push, replayed: {description}").into(),
    );
    let mut operator = toml::Table::new();
    operator.insert("kind".into(), "replay".into());
    operator.insert("file".into(), log_name.into());
    doc.insert("operator".into(), toml::Value::Table(operator));
    let sim = sim_table(&mut doc);
    sim.insert("plant".into(), "physics".into());
    sim.insert("duration".into(), duration.into());
    sim.insert("seed".into(), toml::Value::Integer(seed as i64));
    if !switches.is_empty() {
        let fixtures = doc
            .entry("fixtures")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(fx) = fixtures.as_table_mut() {
            let list = fx
                .entry("switches")
                .or_insert_with(|| toml::Value::Array(Vec::new()));
            if let Some(list) = list.as_array_mut() {
                for &(at, on) in switches {
                    let mut t = toml::Table::new();
                    t.insert("at".into(), at.into());
                    t.insert("on".into(), on.into());
                    list.push(toml::Value::Table(t));
                }
                // The world's own switches first where times tie, as the live
                // loop scheduled them.
                list.sort_by(|a, b| {
                    let at =
                        |v: &toml::Value| v.get("at").and_then(|t| t.as_float()).unwrap_or(0.0);
                    at(a).total_cmp(&at(b))
                });
            }
        }
    }
    // A fault the session ended before never happened in it: the replay, as
    // long as the session, has none of those.
    if let Some(faults) = doc.get_mut("faults").and_then(|f| f.as_array_mut()) {
        faults.retain(|f| number(f, "start") < duration);
    }
    let body = toml::to_string(&doc).map_err(|e| LiveError::Io(e.to_string()))?;
    Ok(format!(
        "# A live session on {}, replayed: `cobot run` of this file gives the\n# session's rows again. The person's force is {log_name}.\n\n{body}",
        world.file
    ))
}

/// A world's name as a person reads it: a bundled world's own, else its file.
fn world_name(world: &World) -> &str {
    world
        .file
        .strip_prefix("<bundled ")
        .and_then(|n| n.strip_suffix('>'))
        .unwrap_or(&world.file)
}

/// Checks every option, and gives the hand's settings: the flags', else the
/// world's person's, else an arm's from the literature (the simulated person's
/// defaults).
pub fn check_options(world: &World, opts: &LiveOptions) -> Result<Hand, LiveError> {
    use crate::world::schema::{self, OperatorSpec};
    let (k, b, cap) = match &world.spec.operator {
        OperatorSpec::Human(h) => (h.stiffness, h.damping, h.max_force),
        OperatorSpec::Goal {
            stiffness, damping, ..
        } => (*stiffness, *damping, schema::default_max_force()),
        _ => (
            schema::default_arm_stiffness(),
            schema::default_arm_damping(),
            schema::default_max_force(),
        ),
    };
    let hand = Hand {
        stiffness: opts.stiffness.unwrap_or(k),
        damping: opts.damping.unwrap_or(b),
        max_force: opts.max_force.unwrap_or(cap),
        key_force: opts.key_force,
    };
    for (flag, v, zero_ok) in [
        ("--stiffness", hand.stiffness, false),
        ("--damping", hand.damping, true),
        ("--max-force", hand.max_force, false),
        ("--key-force", hand.key_force, true),
    ] {
        if !v.is_finite() || v < 0.0 || (!zero_ok && v == 0.0) {
            return Err(LiveError::Setup(format!(
                "{flag} {v}: must be a finite number{}",
                if zero_ok { " >= 0" } else { " > 0" }
            )));
        }
    }
    if !(0.1..=1.0).contains(&opts.rate) {
        return Err(LiveError::Setup(format!(
            "--rate {}: time runs at 0.1 to 1 times the clock",
            opts.rate
        )));
    }
    if opts.seed.is_some_and(|s| s > i64::MAX as u64) {
        return Err(LiveError::Setup(format!(
            "--seed {}: a world's seed is at most {}",
            opts.seed.unwrap_or(0),
            i64::MAX
        )));
    }
    if let Some(d) = opts.duration {
        if !d.is_finite() || d <= 0.0 {
            return Err(LiveError::Setup(format!(
                "--duration {d}: must be a positive number of seconds"
            )));
        }
    }
    Ok(hand)
}

/// `prefix` with `-n` after it for segment `n` (none for 0), and `ext`
/// (`.force.csv` for the force log, `.toml` for the replay world).
pub fn segment_path(prefix: &Path, n: u64, ext: &str) -> PathBuf {
    let name = prefix
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "live".into());
    let name = if n == 0 {
        format!("{name}{ext}")
    } else {
        format!("{name}-{n}{ext}")
    };
    prefix.with_file_name(name)
}

/// The first segment number past every one an earlier session used (its log,
/// world, CSV or recording): a session never writes over an earlier one's
/// files, and its segments' files share their numbers.
fn first_free(prefix: &Path, outputs: &Outputs) -> u64 {
    let used = |n: u64| {
        segment_path(prefix, n, ".force.csv").exists()
            || segment_path(prefix, n, ".toml").exists()
            || outputs
                .csv
                .iter()
                .chain(&outputs.recording)
                .any(|p| crate::session::numbered(p, n).exists())
    };
    (0..=MAX_SEGMENTS)
        .rev()
        .find(|&n| used(n))
        .map_or(0, |n| n + 1)
}

/// The most segment numbers a prefix's files are looked for under.
const MAX_SEGMENTS: u64 = 9999;

/// The segment under way: its force log as it is written.
struct Open {
    index: u64,
    log_path: PathBuf,
    log: std::io::BufWriter<std::fs::File>,
    switches: Vec<(f64, bool)>,
    failed: Option<String>,
}

impl Open {
    fn start(prefix: &Path, index: u64) -> Result<Open, LiveError> {
        let log_path = segment_path(prefix, index, ".force.csv");
        let file = std::fs::File::create(&log_path)
            .map_err(|e| LiveError::Io(format!("{}: {e}", log_path.display())))?;
        let mut log = std::io::BufWriter::new(file);
        writeln!(log, "t,fx,fy")
            .map_err(|e| LiveError::Io(format!("{}: {e}", log_path.display())))?;
        Ok(Open {
            index,
            log_path,
            log,
            switches: Vec::new(),
            failed: None,
        })
    }
}

/// The loop's state between ticks.
struct Live<'a> {
    session: Session,
    world: &'a World,
    hand: Hand,
    opts: &'a LiveOptions,
    seed: u64,
    pose: Pose,
    segment: Open,
    done: Vec<Segment>,
    next_index: u64,
    /// Who drives, where their pointer is (while dragging) and the keys held.
    driver: Option<u64>,
    watchers: Vec<u64>,
    pointer: Option<[f64; 2]>,
    keys: [f64; 2],
    last_force: [f64; 2],
    paused: bool,
    /// Time's rate asked for, and the rate the loop runs at (lower when it could
    /// not keep up).
    rate: f64,
    running_rate: f64,
    slowed: Option<String>,
    /// The clock: simulated time `anchor_sim` was due at `anchor_wall`.
    anchor_wall: Instant,
    anchor_sim: f64,
    pacing: Pacing,
    stats: Stats,
    error: Option<String>,
}

impl Live<'_> {
    fn time(&self) -> f64 {
        self.pose.time
    }

    /// Re-anchors the clock at the current step (after a pause, a reset, a
    /// change of rate).
    fn anchor(&mut self) {
        self.anchor_wall = Instant::now();
        self.anchor_sim = self.time();
    }

    /// The simulated time the clock says it is.
    fn due(&self, now: Instant) -> f64 {
        self.anchor_sim + self.running_rate * now.duration_since(self.anchor_wall).as_secs_f64()
    }

    fn handle(&mut self, msg: Message, from: u64) {
        match msg {
            Message::Take if self.driver == Some(from) => {}
            Message::Take => {
                // Another page takes the handle; the one that drove watches.
                self.watchers.retain(|&w| w != from);
                if let Some(d) = self.driver.replace(from) {
                    self.watchers.push(d);
                }
                self.pointer = None;
                self.keys = [0.0; 2];
            }
            _ if self.driver != Some(from) => self.stats.ignored += 1,
            Message::Drag { x, y } => self.pointer = Some([x, y]),
            Message::Release => self.pointer = None,
            Message::Keys { x, y } => self.keys = [x, y],
            // A failed run waits for a reset: it cannot go on.
            Message::Pause(false) if self.segment.failed.is_some() => self.stats.ignored += 1,
            Message::Pause(on) => {
                self.paused = on;
                self.anchor();
            }
            Message::Rate(r) => {
                self.rate = r;
                self.running_rate = r;
                self.slowed = None;
                self.anchor();
            }
            Message::Fixtures(on) => {
                // The set's own state, which the world's switches also change.
                if self.pose.fixtures.is_some_and(|now| now != on) {
                    if let Some(at) = self.session.switch_fixtures(on) {
                        self.segment.switches.push((at, on));
                    }
                }
            }
            Message::Reset => {
                if let Err(e) = self.new_segment() {
                    self.error = Some(e.to_string());
                }
            }
        }
    }

    /// Ends the segment under way: its last row, its log's last key, its
    /// replay world.
    fn end_segment(&mut self) -> Result<(), LiveError> {
        let t = self.time();
        let io = |e: std::io::Error, p: &Path| LiveError::Io(format!("{}: {e}", p.display()));
        if t == 0.0 && self.segment.failed.is_none() {
            // Not one step: nothing to replay. Its files go.
            for partial in self.session.close().map_err(LiveError::Io)? {
                let _ = std::fs::remove_file(partial);
            }
            std::fs::remove_file(&self.segment.log_path)
                .map_err(|e| io(e, &self.segment.log_path))?;
            return Ok(());
        }
        if self.segment.failed.is_none() {
            if let Err(e) = self.session.finish() {
                self.segment.failed = Some(e.to_string());
            }
        }
        // The last row's force is the one the session's own (null) person gives:
        // nothing (and the world's wavering, which the replay adds alike). The
        // replay's log ends on it too.
        if self.segment.failed.is_none() {
            writeln!(self.segment.log, "{t},0,0").map_err(|e| io(e, &self.segment.log_path))?;
        }
        self.segment
            .log
            .flush()
            .map_err(|e| io(e, &self.segment.log_path))?;
        let kept = self.session.close().map_err(LiveError::Io)?;
        let world_path = segment_path(&self.opts.prefix, self.segment.index, ".toml");
        let log_name = self
            .segment
            .log_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let text = replay_world(self.world, &log_name, t, self.seed, &self.segment.switches)?;
        std::fs::write(&world_path, text).map_err(|e| io(e, &world_path))?;
        self.done.push(Segment {
            index: self.segment.index,
            log: self.segment.log_path.clone(),
            world: world_path,
            duration: t,
            switches: std::mem::take(&mut self.segment.switches),
            failed: self.segment.failed.take(),
            kept,
        });
        Ok(())
    }

    fn new_segment(&mut self) -> Result<(), LiveError> {
        self.end_segment()?;
        let index = self.next_index;
        self.next_index += 1;
        self.segment = Open::start(&self.opts.prefix, index)?;
        self.session
            .reset(Some(self.seed))
            .map_err(|e| LiveError::Setup(e.to_string()))?;
        self.session.pose(&mut self.pose);
        self.pointer = None;
        self.paused = false;
        self.error = None;
        self.anchor();
        Ok(())
    }

    /// What a client's thread handed the loop.
    fn hear(&mut self, input: server::Input) {
        match input {
            server::Input::Joined(id) => {
                self.stats.clients += 1;
                if self.driver.is_none() {
                    self.driver = Some(id);
                } else {
                    self.watchers.push(id);
                }
            }
            server::Input::Left(id) => {
                self.watchers.retain(|&w| w != id);
                if self.driver == Some(id) {
                    // A hand that left lets go.
                    self.pointer = None;
                    self.keys = [0.0; 2];
                    self.driver = (!self.watchers.is_empty()).then(|| self.watchers.remove(0));
                }
            }
            server::Input::Bad(_, why) => self.stats.count_bad(why),
            server::Input::Text(id, text) => match protocol::parse(&text) {
                Ok(msg) => self.handle(msg, id),
                Err(_) => self.stats.count_bad(server::Bad::Malformed),
            },
        }
    }

    /// Steps what the clock says is due at `now` (never skipping one), and
    /// slows time where the loop cannot keep up; `false` when the session is
    /// over (its duration reached, or a failure ends a session of set length).
    fn keep_pace(&mut self, clock: &mut Clock, now: Instant, dt: f64) -> bool {
        if self.paused {
            clock.paused_for += now.duration_since(clock.last).as_secs_f64();
            clock.last = now;
            return true;
        }
        clock.last = now;
        let ended = |t: f64| self.opts.duration.is_some_and(|d| t + 0.5 * dt >= d);
        let due = self.due(now);
        // At most a tenth of a second's worth per wake-up, so that the clients
        // are heard; the rest waits for the next.
        let most = ((0.1 / dt).ceil() as u64).max(1);
        let mut n = 0;
        while self.time() + 0.5 * dt < due && n < most && !self.paused && !ended(self.time()) {
            if !self.step() && self.opts.duration.is_some() {
                // A session of a set length cannot go on past a failure.
                return false;
            }
            n += 1;
        }
        clock.busy += now.elapsed().as_secs_f64();
        let behind = ((self.due(Instant::now()) - self.time()) / self.running_rate).max(0.0);
        clock.frame_lag = clock.frame_lag.max(behind);
        clock.worst = clock.worst.max(behind);
        self.pacing.max_lag = self.pacing.max_lag.max(behind);
        let window = now.duration_since(clock.window_start).as_secs_f64();
        if window >= 1.0 {
            // Stepping took nearly all the wall time and the loop fell behind
            // over it: it cannot keep up, so time slows (no step is skipped)
            // and says so. A stall alone (the machine busy elsewhere, the
            // stepping quick) is caught up by stepping faster, not by slowing.
            if clock.busy > 0.9 * window && clock.worst > FRAME.as_secs_f64() {
                let slower = (self.running_rate * 0.8).max(0.01);
                let msg = format!(
                    "the simulation could not keep up at x{:.2}: time slowed to x{slower:.2}",
                    self.running_rate
                );
                eprintln!("cobot live: {msg}");
                self.slowed = Some(msg);
                self.running_rate = slower;
                self.pacing.slowed += 1;
                self.anchor();
            }
            clock.window_start = now;
            clock.busy = 0.0;
            clock.worst = 0.0;
        }
        if behind > MAX_BEHIND {
            // Far behind after a stall: the clock starts again from here
            // (the lag is reported; every step is still taken).
            self.pacing.stalls += 1;
            self.anchor();
        }
        !ended(self.time())
    }

    /// One control period under the hand's force, logged.
    fn step(&mut self) -> bool {
        let f = self.hand.force(
            self.pointer,
            self.keys,
            self.pose.hand,
            self.pose.hand_velocity,
        );
        let t = self.time();
        let cmd = FlatCommand {
            hand: Some(f),
            ..FlatCommand::default()
        };
        match self.session.step(&cmd) {
            Ok(_) => {
                if let Err(e) = writeln!(self.segment.log, "{t},{},{}", f[0], f[1]) {
                    self.error = Some(format!("{}: {e}", self.segment.log_path.display()));
                }
                self.last_force = f;
                self.session.pose(&mut self.pose);
                true
            }
            Err(e) => {
                // The run failed on this step (the force was applied: it is
                // logged), or cannot go on: keep what it recorded, and wait for a
                // reset.
                if matches!(e, crate::sim::StepError::Run(_)) {
                    let _ = writeln!(self.segment.log, "{t},{},{}", f[0], f[1]);
                }
                eprintln!("cobot live: segment {}: {e}", self.segment.index);
                if self.segment.failed.is_none() {
                    self.segment.failed = Some(e.to_string());
                }
                self.error = Some(format!("{e}; reset starts a new segment"));
                self.paused = true;
                false
            }
        }
    }

    fn state(&self, lag: f64) -> String {
        protocol::State {
            kind: "state",
            pose: &self.pose,
            pointer: self.pointer,
            push: self.last_force,
            paused: self.paused,
            rate: self.running_rate,
            asked_rate: self.rate,
            fixtures: self.pose.fixtures.unwrap_or(false),
            switchable: self.pose.fixtures.is_some(),
            segment: self.segment.index,
            driver: self.driver,
            lag,
            slowed: self.slowed.as_deref(),
            error: self.error.as_deref(),
            bad: self.stats.bad,
        }
        .to_json()
    }
}

/// Runs a live session of `world` until `stop` is set (or the duration is
/// reached): `announce` is given the URL once the page is served.
pub fn run(
    world: &World,
    opts: &LiveOptions,
    stop: &AtomicBool,
    announce: &mut dyn FnMut(&str),
) -> Result<Report, LiveError> {
    let hand = check_options(world, opts)?;
    let live_world = session_world(world, opts.duration)?;
    let first = first_free(&opts.prefix, &opts.outputs);
    let outputs = Outputs {
        first,
        ..opts.outputs.clone()
    };
    let mut session =
        Session::new(&live_world, outputs).map_err(|e| LiveError::Setup(e.to_string()))?;
    let layout = session.layout().clone();
    let dt = layout.dt;
    let seed = opts.seed.unwrap_or(live_world.spec.sim.seed);
    let segment = Open::start(&opts.prefix, first)?;
    session
        .reset(Some(seed))
        .map_err(|e| LiveError::Setup(e.to_string()))?;
    let server = server::Server::start(opts.addr).map_err(LiveError::Setup)?;
    let switchable = live_world.spec.fixtures.is_some();
    server.hub.set_scene(protocol::scene(
        &layout,
        world_name(world),
        &hand,
        switchable,
    ));
    let mut live = Live {
        session,
        world: &live_world,
        hand,
        opts,
        seed,
        pose: Pose::default(),
        segment,
        done: Vec::new(),
        next_index: first + 1,
        driver: None,
        watchers: Vec::new(),
        pointer: None,
        keys: [0.0; 2],
        last_force: [0.0; 2],
        paused: false,
        rate: opts.rate,
        running_rate: opts.rate,
        slowed: None,
        anchor_wall: Instant::now(),
        anchor_sim: 0.0,
        pacing: Pacing::default(),
        stats: Stats::default(),
        error: None,
    };
    live.session.pose(&mut live.pose);
    announce(&server.url());
    live.anchor();
    let mut clock = Clock::new();
    while !stop.load(Ordering::Relaxed) {
        // What the clients sent: never waited for.
        while let Ok(input) = server.inputs.try_recv() {
            live.hear(input);
        }
        let now = Instant::now();
        if !live.keep_pace(&mut clock, now, dt) {
            break;
        }
        if now >= clock.next_frame {
            clock.frame(&mut live.pacing, now);
            server.hub.publish(live.state(clock.frame_lag));
            clock.frame_lag = 0.0;
            let _ = live.segment.log.flush();
        }
        std::thread::sleep(TICK);
    }
    let (started, paused_for) = (clock.started, clock.paused_for);
    live.pacing.wall = started.elapsed().as_secs_f64() - paused_for;
    live.pacing.simulated = live.done.iter().map(|s| s.duration).sum::<f64>() + live.time();
    server.hub.stop.store(true, Ordering::Relaxed);
    live.end_segment()?;
    live.stats.refused = server.hub.refused.load(Ordering::Relaxed);
    live.stats.dropped = server.hub.dropped.load(Ordering::Relaxed);
    live.stats.flood = server.hub.flood.load(Ordering::Relaxed);
    Ok(Report {
        segments: live.done,
        pacing: live.pacing,
        stats: live.stats,
    })
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for s in &self.segments {
            write!(
                f,
                "segment {}: {:.3} s, force log {}, replay world {}",
                s.index,
                s.duration,
                s.log.display(),
                s.world.display()
            )?;
            if !s.switches.is_empty() {
                write!(f, ", {} fixture switches", s.switches.len())?;
            }
            writeln!(f)?;
            if let Some(why) = &s.failed {
                writeln!(f, "  the run stopped early: {why}")?;
            }
            for k in &s.kept {
                writeln!(f, "  kept what was recorded up to there: {}", k.display())?;
            }
        }
        let p = &self.pacing;
        let share = if p.frames > 0 {
            100.0 * p.late_frames as f64 / p.frames as f64
        } else {
            0.0
        };
        writeln!(
            f,
            "pacing: {:.3} s simulated in {:.3} s of wall time (not counting pauses); largest lag {:.1} ms; {} of {} frames late ({share:.2} %)",
            p.simulated,
            p.wall,
            p.max_lag * 1e3,
            p.late_frames,
            p.frames
        )?;
        if p.slowed > 0 {
            writeln!(
                f,
                "  the loop could not keep up {} times and slowed time",
                p.slowed
            )?;
        }
        if p.stalls > 0 {
            writeln!(
                f,
                "  it stalled {} times (more than {MAX_BEHIND} s behind) and restarted the clock",
                p.stalls
            )?;
        }
        let s = &self.stats;
        writeln!(
            f,
            "clients: {} connected, {} refused; messages: {} bad ({} malformed, {} binary, {} oversized, {} broken frames), {} past the rate dropped, {} from watchers ignored, {} with no room in the queue",
            s.clients, s.refused, s.bad, s.malformed, s.binary, s.oversized, s.protocol, s.flood, s.ignored, s.dropped
        )
    }
}
