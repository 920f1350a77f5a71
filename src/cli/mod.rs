//! The `cobot` command line. `main.rs` only calls [`main`]; everything here is
//! testable without the binary.

mod live;
mod outputs;
mod plot;
mod run;
mod sweep;

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code of a bad input (nothing ran).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run that failed (divergence, NaN, singularity).
pub const EXIT_RUN_FAILED: u8 = 1;

#[derive(Parser, Debug)]
#[command(name = "cobot", version, about = "Simulation testbed for cobot control: the path-following framework on kinematic and rigid-body cobot plants", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a world and print a summary.
    #[command(
        after_help = "Examples:\n  cobot run worlds/scooter_helix.toml\n  cobot run jib_line --csv jib.csv --json\n  cobot run worlds/jib_circle.toml --set controller.lambda=3\n  cobot run scooter_helix --plant physics --csv helix.csv\n  cobot run scooter_shove --save shove.rrd --spawn"
    )]
    Run(RunArgs),
    /// Push a world's cobot yourself: a page on 127.0.0.1 where the mouse drags
    /// the handle, paced to the clock, recorded as a force log and a replay world.
    #[command(
        after_help = "Examples:\n  cobot live study_walls\n  cobot live study_guide --out pilot --csv pilot.csv\n  cobot live jib_wall --stiffness 200 --rate 0.5\n\nThe printed URL carries the session's token; only a page opened from it may drive.\nCtrl-C ends the session and keeps what it recorded (docs/live.md)."
    )]
    Live(live::LiveArgs),
    /// Validate world files without running them; one line per problem.
    #[command(after_help = "Example:\n  cobot check worlds/*.toml")]
    Check {
        /// World files (or bundled world names).
        #[arg(required = true)]
        worlds: Vec<String>,
        /// Overrides applied before validation, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
        set: Vec<(String, String)>,
        /// The plant to check the worlds for: `physics` or `kinematic`
        /// (overrides sim.plant, as for `run`).
        #[arg(long, value_parser = PLANTS)]
        plant: Option<String>,
    },
    /// The facts of a world before a run: the path's length and tightest radius,
    /// the steering its tightest point needs at the top speed against the servos, the grip
    /// against the largest force expected, and the fixtures.
    #[command(
        after_help = "Examples:\n  cobot info scooter_helix\n  cobot info jib_line --plant physics\n  cobot info worlds/jib_wall.toml --json"
    )]
    Info {
        /// A world file, or the name of a bundled world.
        world: String,
        /// Overrides applied first, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
        set: Vec<(String, String)>,
        /// Print the facts as one JSON object.
        #[arg(long)]
        json: bool,
        /// The plant the facts are for: `physics` or `kinematic` (overrides
        /// sim.plant, as for `run`).
        #[arg(long, value_parser = PLANTS)]
        plant: Option<String>,
    },
    /// List the bundled worlds.
    #[command(after_help = "Example:\n  cobot worlds")]
    Worlds,
    /// Every world field: what the parser takes (asked of the parser itself), its
    /// default, and its rule, unit and meaning from docs/worlds.md.
    #[command(
        after_help = "Examples:\n  cobot schema\n  cobot schema --json\n  cobot schema | grep -A4 '^operator'"
    )]
    Schema {
        /// One JSON array of the fields.
        #[arg(long)]
        json: bool,
    },
    /// Run a world many times with fields varied, in parallel; one row per case.
    #[command(
        after_help = "Examples:\n  cobot sweep scooter_helix --vary model.wheels.0.x=0.24:0.26:5 --csv wheels.csv\n  cobot sweep jib_line --set \"path.point=[0.0, -1.0]\" --vary model.rho=uniform:0.9:1.1 --samples 32 --seed 1\n  cobot sweep jib_line --vary \"controller.lambda=[1, 2, 4]\" --vary model.rho=normal:1:0.05 --samples 64 --design lhs\n  cobot sweep scooter_helix --vary controller.lambda=log:0.5:8:9 --shard 0/4 --csv part0.csv\n  cobot sweep scooter_helix --vary controller.lambda=log:0.5:8:9 --case 3 --save case3.rrd"
    )]
    Sweep(sweep::SweepArgs),
    /// Join the CSVs of a sweep's shards (`cobot sweep ... --shard K/N --csv`) into
    /// the CSV the whole sweep writes on one machine.
    #[command(
        after_help = "Example:\n  cobot sweep jib_line --vary model.rho=0.9:1.1:40 --shard 0/2 --csv s0.csv\n  cobot sweep jib_line --vary model.rho=0.9:1.1:40 --shard 1/2 --csv s1.csv\n  cobot merge sweep.csv s0.csv s1.csv"
    )]
    Merge {
        /// The merged CSV.
        out: PathBuf,
        /// Every shard's CSV, in any order.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// A static figure (SVG or PNG) of a run's CSV (the traced path over the planned one,
    /// |dR| and the error components against s, steering angles and rates, slip,
    /// the task path in (x, y, theta)) or of a sweep's (each metric against the
    /// varied value).
    #[command(
        after_help = "Examples:\n  cobot run jib_line --csv jib.csv && cobot plot jib.csv -o jib.svg\n  cobot plot free.csv guide.csv walls.csv -o study.png --panel person\n  cobot plot helix.csv -o fig10.svg --panel components\n  cobot sweep jib_line --vary model.rho=0.9:1.1:9 --csv rho.csv && cobot plot rho.csv -o rho.svg"
    )]
    Plot {
        /// A CSV written by `cobot run --csv` or `cobot sweep --csv`; several runs'
        /// CSVs draw over each other, each series named by its file.
        #[arg(required = true)]
        csv: Vec<PathBuf>,
        /// The figure: FIG.svg or FIG.png.
        #[arg(short = 'o', long = "out", value_name = "FIG.svg")]
        out: PathBuf,
        /// Draw one chart only, by its name (a run's: floor, error, components,
        /// steering, rates, and what its CSV has, such as slip or payload; a
        /// sweep's: a metric's name). An unknown name lists the CSV's charts.
        #[arg(long)]
        panel: Option<String>,
        /// The figure's title (default: the CSV's file name).
        #[arg(long)]
        title: Option<String>,
        /// The world the runs ran in (a file or a bundled world's name): the
        /// floor chart draws its obstacles, walls and guides.
        #[arg(long, value_name = "WORLD")]
        world: Option<String>,
        /// Overrides of that world, as for `run` (the plant, say, whose
        /// obstacles to draw).
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override, requires = "world")]
        set: Vec<(String, String)>,
    },
}

#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// A world file, or the name of a bundled world (see `cobot worlds`).
    pub world: String,
    /// Change a world field for this run (repeatable): `--set controller.lambda=3`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = cobot::world::parse_override)]
    pub set: Vec<(String, String)>,
    /// Write one CSV row per logged step (written as FILE.partial until the run completes).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// After the run, draw its figure (as `cobot plot`) to FIG.svg or FIG.png.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// The plant: `physics` (rapier rigid bodies; the default where the cobot has a
    /// physics model) or `kinematic` (the paper's ideal simulation). Overrides sim.plant.
    #[arg(long, value_parser = PLANTS)]
    pub plant: Option<String>,
    /// Log every N-th step (overrides sim.log_every).
    #[arg(long, value_name = "N")]
    pub log_every: Option<u64>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
}

/// Where a run's Rerun recording goes: a file, a viewer spawned, one running.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ViewerArgs {
    /// Save a Rerun recording (written as NAME.partial.rrd until the run completes).
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Spawn a Rerun viewer (a `rerun` executable of version 0.36.3 on PATH) and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// With --spawn or --connect: when no viewer answers, warn and run on (saving, if --save).
    #[arg(long)]
    pub viewer_optional: bool,
    /// Stream to a running Rerun viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect: Option<String>,
}

impl ViewerArgs {
    pub fn sinks(&self) -> cobot::record::Sinks {
        cobot::record::Sinks {
            save: self.save.clone(),
            spawn: self.spawn,
            connect: self.connect.clone(),
            viewer_optional: self.viewer_optional,
        }
    }
}

use cobot::world::bundled::WORLDS as BUNDLED;
use cobot::world::load as load_world;

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Live(args) => live::live(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Merge { out, shards } => sweep::merge(&out, &shards),
        Command::Plot {
            csv,
            out,
            panel,
            title,
            world,
            set,
        } => plot::plot(
            &csv,
            &out,
            panel.as_deref(),
            title.as_deref(),
            world.as_deref(),
            &set,
        ),
        Command::Check {
            worlds,
            mut set,
            plant,
        } => {
            with_plant(&mut set, plant.as_deref());
            check(&worlds, &set)
        }
        Command::Info {
            world,
            mut set,
            json,
            plant,
        } => {
            with_plant(&mut set, plant.as_deref());
            info(&world, &set, json)
        }
        Command::Schema { json } => {
            let entries = cobot::world::fields::schema();
            if json {
                println!("{}", serde_json::to_string(&entries).unwrap_or_default());
            } else {
                print!("{}", cobot::world::fields::print(&entries));
            }
            ExitCode::SUCCESS
        }
        Command::Worlds => {
            for (name, text) in BUNDLED {
                let desc = text
                    .parse::<toml::Table>()
                    .ok()
                    .and_then(|t| {
                        t.get("description")
                            .and_then(|d| d.as_str())
                            .map(str::to_string)
                    })
                    .unwrap_or_default();
                println!("{name:<22} {desc}");
            }
            ExitCode::SUCCESS
        }
    }
}

fn info(world: &str, set: &[(String, String)], json: bool) -> ExitCode {
    let loaded = match load_world(world, set) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let scenario = match loaded.build() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let facts = cobot::world::info::Facts::of(&loaded, &scenario);
    if json {
        println!("{}", serde_json::to_string(&facts).unwrap_or_default());
    } else {
        print!("{facts}");
        if let Some(w) = loaded.warnings_display() {
            println!("{w}");
        }
    }
    ExitCode::SUCCESS
}

/// Loads a world as a command needs it: its problems printed and exit code 2
/// when it cannot be read, its warnings printed when it can.
pub(crate) fn load_checked(
    world: &str,
    set: &[(String, String)],
) -> Result<cobot::world::World, ExitCode> {
    match load_world(world, set) {
        Ok(w) => {
            if let Some(warn) = w.warnings_display() {
                eprintln!("{warn}");
            }
            Ok(w)
        }
        Err(e) => {
            eprintln!("{e}");
            Err(ExitCode::from(EXIT_BAD_INPUT))
        }
    }
}

/// Refuses outputs that name the world file or each other, before anything runs.
pub(crate) fn check_outputs(
    world: &str,
    outputs: &[(&str, &Option<PathBuf>)],
) -> Result<(), String> {
    let given: Vec<(&str, &PathBuf)> = outputs
        .iter()
        .filter_map(|(flag, p)| p.as_ref().map(|p| (*flag, p)))
        .collect();
    for (k, (flag, path)) in given.iter().enumerate() {
        if Path::new(world).exists() && cobot::sweep::table::same_file(path, Path::new(world)) {
            return Err(format!(
                "{flag} {}: is the world file; it would be overwritten",
                path.display()
            ));
        }
        for (other, p) in &given[..k] {
            if cobot::sweep::table::same_file(path, p) {
                return Err(format!(
                    "{flag} {}: is also given to {other}; give each output its own file",
                    path.display()
                ));
            }
        }
    }
    Ok(())
}

/// The plants `--plant` takes.
pub(crate) const PLANTS: [&str; 2] = ["physics", "kinematic"];

/// `--plant P` as the override it stands for, `--set sim.plant="P"`, last.
pub(crate) fn with_plant(set: &mut Vec<(String, String)>, plant: Option<&str>) {
    if let Some(p) = plant {
        set.push((cobot::world::PLANT_KEY.into(), format!("\"{p}\"")));
    }
}

fn check(worlds: &[String], set: &[(String, String)]) -> ExitCode {
    let mut bad = false;
    for w in worlds {
        match load_world(w, set) {
            Ok(world) => {
                if let Some(warn) = world.warnings_display() {
                    println!("{warn}");
                }
                println!("{}: ok", world.file);
            }
            Err(e) => {
                bad = true;
                println!("{e}");
            }
        }
    }
    if bad {
        ExitCode::from(EXIT_BAD_INPUT)
    } else {
        ExitCode::SUCCESS
    }
}
