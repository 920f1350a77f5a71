//! Where a recording goes (a file, a spawned viewer, a running one) and the
//! default layout it opens with.

use super::rerun::{self, RecordingStream};

/// What a world has that its default layout shows: its columns (the task
/// coordinates, the physics plant, obstacles, a payload, a person who reacts),
/// and whether it has fixtures or faults.
#[derive(Clone, Debug)]
pub struct Features {
    pub columns: crate::output::columns::Columns,
    pub fixtures: bool,
    pub faults: bool,
    /// An arm's joint count (0 for a cobot without joints of its own).
    pub joints: usize,
}

/// The viewer's default layout, chosen from what the world has: the floor plan
/// (beside a 3D view of the task space where it has three coordinates or more;
/// two are the floor plan itself), the error and steering plots, the slip on
/// the physics plant, then a row of what the world is about (the progress along
/// the path, an arm's joint angles, the kinetic energy and the CVTs' forces, a
/// payload's swing or slide, obstacles' contact force and clearance, the mode
/// with fixtures or faults, the CVTs' disagreement with faults, a wall's
/// penetration), the person's row for a person who reacts, and the event log.
/// Every series the registry of columns plots in such a world has a view here
/// (tests/suite/recording.rs holds the two to each other).
pub fn blueprint(f: &Features) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial2DView, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
    };
    let c = &f.columns;
    let view = |name: &str, origin: &str| -> rerun::blueprint::ContainerLike {
        TimeSeriesView::new(name).with_origin(origin).into()
    };
    // The views name the task coordinates they show.
    let named = c.coordinates.join(", ");
    let mut plots: Vec<rerun::blueprint::ContainerLike> = vec![
        view(&format!("Error dR ({named})"), "plots/error"),
        // Angles (rad) and rates (rad/s) on separate axes.
        view("Steering angle", "plots/steering/phi"),
        TimeSeriesView::new("Steering rate, commanded and measured")
            .with_origin("plots/steering")
            .with_contents([
                "+ /plots/steering/rate/**",
                "+ /plots/steering/rate_measured/**",
            ])
            .into(),
    ];
    if c.physics {
        plots.push(view("Lateral slip", "plots/slip"));
    }
    // The plan's own flip (on `floor`) applies below the view's origin.
    let floor: rerun::blueprint::ContainerLike = Spatial2DView::new("Floor plan (m, y up)")
        .with_origin("/")
        .with_contents(["+ /floor/**"])
        .into();
    let top: rerun::blueprint::ContainerLike = if c.coordinates.len() >= 3 {
        Horizontal::new([
            Spatial3DView::new(format!("Task space ({named})"))
                .with_origin("task")
                .into(),
            floor,
        ])
        .with_column_shares([2.0, 3.0])
        .into()
    } else {
        floor
    };
    let mut rows: Vec<rerun::blueprint::ContainerLike> = vec![top, Horizontal::new(plots).into()];
    let mut about: Vec<rerun::blueprint::ContainerLike> =
        vec![view("Along the path: s_p, s_p', speed", "plots/path")];
    if f.joints > 0 {
        about.push(view("Joint angles (rad; m for a slide)", "plots/joints"));
    }
    if c.physics {
        about.push(view("Kinetic energy (J)", "plots/kinetic_energy"));
        about.push(view("The CVTs' constraint forces (N)", "plots/force"));
    }
    match c.payload {
        Some(crate::output::columns::PayloadColumn::Swing) => {
            about.push(view("The load's swing (rad)", "plots/payload"))
        }
        Some(crate::output::columns::PayloadColumn::Slide) => {
            about.push(view("The box's slide on the deck (m)", "plots/payload"))
        }
        None => {}
    }
    if c.obstacles {
        about.push(view("Contact force (N)", "plots/contact/force"));
        about.push(view(
            "Clearance to the obstacles (m)",
            "plots/contact/clearance",
        ));
    }
    if f.fixtures || f.faults {
        about.push(view("Mode and fixture", "plots/mode"));
    }
    if f.faults {
        about.push(view("The CVTs' disagreement", "plots/disagreement"));
    }
    if f.fixtures {
        about.push(view("Penetration into a wall (m)", "plots/penetration"));
    }
    rows.push(Horizontal::new(about).into());
    if c.human {
        rows.push(
            Horizontal::new([
                view("Handle and intent, x (m)", "plots/person/x"),
                view("Handle and intent, y (m)", "plots/person/y"),
                view("The person's force and power", "plots/person/effort"),
                view(
                    "Passivity: work in and margin (J)",
                    "plots/person/passivity",
                ),
            ])
            .into(),
        );
    }
    rows.push(TextLogView::new("Events").with_origin("events").into());
    // The views of space over the plots, the event log under them.
    let mut shares = vec![2.5f32];
    shares.extend(std::iter::repeat_n(1.0, rows.len() - 2));
    shares.push(0.8);
    // Time follows the latest step: a live run as it goes, a saved one at its end
    // (the whole path; the time line scrubs back).
    Blueprint::new(Vertical::new(rows).with_row_shares(shares)).with_time_panel(
        rerun::blueprint::TimePanel::new()
            .with_play_state(rerun::blueprint::components::PlayState::Following),
    )
}

/// Whether something accepts connections at a viewer URL's host and port
/// (`rerun+http://HOST:PORT/...`), within a second.
fn viewer_listens(url: &str) -> Result<(), String> {
    use std::net::ToSocketAddrs;
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let authority = rest.split('/').next().unwrap_or_default();
    let addrs: Vec<std::net::SocketAddr> = authority
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {authority} ({e})"))?
        .collect();
    for addr in &addrs {
        if std::net::TcpStream::connect_timeout(addr, std::time::Duration::from_secs(1)).is_ok() {
            return Ok(());
        }
    }
    Err(format!("no Rerun viewer listens at {authority}"))
}

/// Where a run's recording goes.
#[derive(Clone, Debug, Default)]
pub struct Sinks {
    /// Save to this `.rrd` (written as `NAME.partial.rrd` until the run completes).
    pub save: Option<std::path::PathBuf>,
    /// Spawn a viewer and stream to it.
    pub spawn: bool,
    /// Stream to a running viewer at this URL.
    pub connect: Option<String>,
    /// When the viewer cannot be spawned, warn and run on with the other sinks.
    pub viewer_optional: bool,
}

/// How to install a viewer, for the message when none is found.
pub const VIEWER_HINT: &str = "install a viewer of the same version with `pip install rerun-sdk==0.36.3` or `cargo install rerun-cli@0.36.3 --locked`, and make sure `rerun` is on PATH";

impl Sinks {
    pub fn any(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some()
    }

    /// The file a run writes while it goes: `NAME.partial.rrd`.
    pub fn partial_path(&self) -> Option<std::path::PathBuf> {
        self.save.as_ref().map(|p| {
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            p.with_file_name(format!("{stem}.partial.rrd"))
        })
    }

    /// Opens the recording stream with every sink asked for, or says why not.
    pub fn open(
        &self,
        name: &str,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<RecordingStream, String> {
        use rerun::sink::LogSink;
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = self.partial_path() {
            let given = self.save.as_deref().unwrap_or(&path);
            let file = rerun::sink::FileSink::new(&path).map_err(|e| {
                format!(
                    "--save {}: cannot write {} while the run goes ({e})",
                    given.display(),
                    path.display()
                )
            })?;
            sinks.push(Box::new(file));
        }
        if self.spawn {
            let opts = rerun::SpawnOptions::default();
            match rerun::spawn(&opts) {
                Ok(_) => {
                    let url = format!("rerun+http://{}/proxy", opts.connect_addr());
                    sinks.push(Box::new(rerun::sink::GrpcSink::new(url.parse().map_err(|e| format!("--spawn: {e}"))?)));
                }
                Err(e) if self.viewer_optional => eprintln!("warning: --spawn: could not start a Rerun viewer ({e}); running on without it; {VIEWER_HINT}"),
                Err(e) => return Err(format!("--spawn: could not start a Rerun viewer ({e}); {VIEWER_HINT} (or add --viewer-optional to run without it)")),
            }
        }
        if let Some(url) = &self.connect {
            let uri = url.parse().map_err(|e| format!("--connect {url}: not a Rerun viewer URL ({e}); the default is rerun+http://127.0.0.1:9876/proxy"))?;
            // The stream connects lazily and drops what no viewer takes: ask
            // first whether anything listens there, so that a run does not
            // stream into nothing and say nothing.
            match viewer_listens(url) {
                Ok(()) => sinks.push(Box::new(rerun::sink::GrpcSink::new(uri))),
                Err(why) if self.viewer_optional => eprintln!("warning: --connect {url}: {why}; running on without it; {VIEWER_HINT}"),
                Err(why) => return Err(format!("--connect {url}: {why}; {VIEWER_HINT} (or add --viewer-optional to run without it)")),
            }
        }
        let rec = rerun::RecordingStreamBuilder::new("cobot")
            .recording_name(name)
            .with_default_blueprint(blueprint)
            .buffered()
            .map_err(|e| format!("recording: {e}"))?;
        rec.set_sink(Box::new(rerun::sink::MultiSink::new(sinks)));
        Ok(rec)
    }
}
