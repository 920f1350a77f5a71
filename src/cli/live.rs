//! `cobot live`: the flags to a live session's options, the URL and the report
//! on the terminal.

use super::{EXIT_BAD_INPUT, EXIT_RUN_FAILED};
use cobot::live::{LiveError, LiveOptions};
use cobot::session::Outputs;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args, Clone, Debug)]
pub struct LiveArgs {
    /// A world file, or the name of a bundled world (see `cobot worlds`).
    pub world: String,
    /// Change a world field for this session (repeatable), as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
    pub set: Vec<(String, String)>,
    /// The port to serve the page on (default: one the system picks).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// The address to serve on. Another than 127.0.0.1 lets other machines
    /// reach the page (the token still guards it).
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// The hand's spring from the pointer to the handle, N/m (default: the
    /// world's person's, else 400).
    #[arg(long, value_name = "N/m", allow_negative_numbers = true)]
    pub stiffness: Option<f64>,
    /// The hand's damping, N s/m (default: the world's person's, else 20).
    #[arg(long, value_name = "N s/m", allow_negative_numbers = true)]
    pub damping: Option<f64>,
    /// The largest force the hand gives, N (default: the world's person's, else 200).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub max_force: Option<f64>,
    /// The arrow keys' push, N.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 20.0,
        allow_negative_numbers = true
    )]
    pub key_force: f64,
    /// Time's rate at the start, 0.1 to 1 (the page changes it).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub rate: f64,
    /// End the session after this much simulated time, s (default: at Ctrl-C).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// The force logs' and replay worlds' names: PREFIX.force.csv and
    /// PREFIX.toml, a reset's PREFIX-1.force.csv, ... (never over earlier ones).
    #[arg(long, value_name = "PREFIX")]
    pub out: Option<PathBuf>,
    /// The run's seed (default: the world's sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write each segment's CSV, as `cobot run` does (a reset's: FILE-1.csv, ...).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Each segment's Rerun recording (a reset's: FILE-1.rrd, ...).
    #[command(flatten)]
    pub viewer: super::ViewerArgs,
    /// Print the report as one JSON object at the end.
    #[arg(long)]
    pub json: bool,
}

pub fn live(args: &LiveArgs) -> ExitCode {
    let world = match super::load_checked(&args.world, &args.set) {
        Ok(w) => w,
        Err(code) => return code,
    };
    let stem = std::path::Path::new(&args.world)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "session".into());
    let prefix = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}-live")));
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            eprintln!("--out {}: no folder {}", prefix.display(), dir.display());
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    }
    // The force log and the replay world are outputs too: no other may be one.
    let log = Some(cobot::live::segment_path(&prefix, 0, ".force.csv"));
    let replay = Some(cobot::live::segment_path(&prefix, 0, ".toml"));
    if let Err(e) = super::check_outputs(
        &args.world,
        &[
            ("--out (the force log)", &log),
            ("--out (the replay world)", &replay),
            ("--csv", &args.csv),
            ("--save", &args.viewer.save),
        ],
    ) {
        eprintln!("{e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if !args.bind.is_loopback() {
        eprintln!(
            "warning: --bind {}: the page is reachable from other machines; only the URL's token keeps them from driving",
            args.bind
        );
    }
    let opts = LiveOptions {
        addr: SocketAddr::new(args.bind, args.port),
        stiffness: args.stiffness,
        damping: args.damping,
        max_force: args.max_force,
        key_force: args.key_force,
        rate: args.rate,
        duration: args.duration,
        prefix,
        outputs: Outputs {
            csv: args.csv.clone(),
            recording: args.viewer.save.clone(),
            spawn: args.viewer.spawn,
            connect: args.viewer.connect.clone(),
            viewer_optional: args.viewer.viewer_optional,
            ..Outputs::default()
        },
        seed: args.seed,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    // On stderr, as a notebook server's address: stdout is the report's. The
    // session announces itself once it has the world on the physics plant (a
    // world it cannot run there is refused before): then a world that asked
    // for the other plant is warned about.
    let kinematic = world.spec.sim.plant == Some(cobot::world::schema::PlantKind::Kinematic);
    let mut announce = |url: &str| {
        if kinematic {
            eprintln!(
                "warning: {}: sim.plant = \"kinematic\" is set, but a live session runs the physics plant (a person's force moves it)",
                world.file
            );
        }
        eprintln!("cobot live: {} on the physics plant", world.file);
        eprintln!("open {url}");
        eprintln!("(Ctrl-C ends the session and keeps what it recorded)");
    };
    match cobot::live::run(&world, &opts, &stop, &mut announce) {
        Ok(report) => {
            if args.json {
                match serde_json::to_string(&report) {
                    Ok(j) => println!("{j}"),
                    Err(e) => eprintln!("the report as JSON: {e}"),
                }
            } else {
                print!("{report}");
            }
            if report.segments.iter().any(|s| s.failed.is_some()) {
                ExitCode::from(EXIT_RUN_FAILED)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(LiveError::Setup(e)) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(LiveError::Io(e)) => {
            eprintln!("cobot live: {e}");
            ExitCode::from(EXIT_RUN_FAILED)
        }
    }
}
