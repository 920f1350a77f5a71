//! The sweep on a real batch engine: a single-node Slurm cluster on 127.0.0.1
//! (munged, slurmctld and slurmd in a temporary folder), fed the repository's
//! own scripts (deploy/slurm), and the Kubernetes manifest read as YAML.
//! Debian's `slurmctld`, `slurmd`, `slurm-client` and `munge` are installed
//! where they are missing (the test command runs as root on a fresh machine);
//! where they cannot be, the test fails with the reason.

use crate::common::cli::{cobot, text, tmp};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The sweep every run here makes: eight short cases of `jib_line`.
const WORLD: &str = "jib_line";
const ARGS: &[&str] = &[
    "--set",
    "sim.duration=0.5",
    "--vary",
    "model.rho=[0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2, 1.3]",
];
const SHARDS: usize = 4;

/// The daemons of one cluster, stopped by their process ids when dropped, and
/// the folder that holds its configuration, state and logs, removed with them.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<Child>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for d in &mut self.daemons {
            let _ = d.kill();
            let _ = d.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn installed() -> bool {
    [
        "/usr/sbin/slurmctld",
        "/usr/sbin/slurmd",
        "/usr/bin/sbatch",
        "/usr/sbin/munged",
    ]
    .iter()
    .all(|p| Path::new(p).exists())
}

/// Installs Slurm and munge from Debian's packages where they are missing.
fn install() {
    crate::common::apt::install(&["slurmctld", "slurmd", "slurm-client", "munge"], installed);
}

/// A port nobody listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port on 127.0.0.1")
}

/// Polls `done` every 100 ms for at most `limit`, failing with `what`.
fn wait_for(limit: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(
            start.elapsed() < limit,
            "timed out after {limit:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

impl Cluster {
    fn start() -> Cluster {
        install();
        let dir = tmp(&format!("slurm-{}", free_port()));
        let _ = std::fs::remove_dir_all(&dir);
        for d in ["state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let at = |p: &str| dir.join(p).display().to_string();
        let key: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        std::fs::write(dir.join("munge.key"), key).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(
            dir.join("munge.key"),
            std::fs::Permissions::from_mode(0o600),
        )
        .unwrap();
        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=cobot\nSlurmctldHost={host}(127.0.0.1)\nSlurmctldPort={}\nSlurmdPort={}\n\
                 AuthType=auth/munge\nAuthInfo=socket={}\nCredType=cred/munge\n\
                 SlurmUser=root\nSlurmdUser=root\nStateSaveLocation={}\nSlurmdSpoolDir={}\n\
                 SlurmctldPidFile={}\nSlurmdPidFile={}\nSlurmctldLogFile={}\nSlurmdLogFile={}\n\
                 ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
                 SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\nSchedulerType=sched/builtin\n\
                 MpiDefault=none\nReturnToService=2\nJobCompType=jobcomp/none\n\
                 AccountingStorageType=accounting_storage/none\n\
                 NodeName={host} NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n\
                 PartitionName=cobot Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
                free_port(),
                free_port(),
                at("munge.socket"),
                at("state"),
                at("spool"),
                at("slurmctld.pid"),
                at("slurmd.pid"),
                at("log/slurmctld.log"),
                at("log/slurmd.log"),
            ),
        )
        .unwrap();
        let mut cluster = Cluster {
            dir: dir.clone(),
            conf: conf.clone(),
            daemons: Vec::new(),
        };
        let spawn = |program: &str, args: &[String], log: &str| {
            Command::new(program)
                .args(args)
                .env("SLURM_CONF", &conf)
                .stdin(Stdio::null())
                .stdout(std::fs::File::create(dir.join("log").join(log)).unwrap())
                .stderr(
                    std::fs::File::create(dir.join("log").join(log).with_extension("err")).unwrap(),
                )
                .spawn()
                .unwrap_or_else(|e| panic!("{program}: {e}"))
        };
        cluster.daemons.push(spawn(
            "/usr/sbin/munged",
            &[
                "-F".into(),
                "-f".into(),
                format!("--socket={}", at("munge.socket")),
                format!("--key-file={}", at("munge.key")),
                format!("--pid-file={}", at("munged.pid")),
                format!("--seed-file={}", at("munged.seed")),
                format!("--log-file={}", at("log/munged.log")),
            ],
            "munged.out",
        ));
        wait_for(Duration::from_secs(10), "munged's socket", || {
            dir.join("munge.socket").exists()
        });
        let conf_arg = conf.display().to_string();
        cluster.daemons.push(spawn(
            "/usr/sbin/slurmctld",
            &["-D".into(), "-f".into(), conf_arg.clone()],
            "slurmctld.out",
        ));
        cluster.daemons.push(spawn(
            "/usr/sbin/slurmd",
            &["-D".into(), "-f".into(), conf_arg],
            "slurmd.out",
        ));
        wait_for(Duration::from_secs(30), "the node to come up idle", || {
            cluster.slurm("sinfo", &["-h", "-o", "%T"]).trim() == "idle"
        });
        cluster
    }

    /// A Slurm command's standard output (empty where it fails).
    fn slurm(&self, program: &str, args: &[&str]) -> String {
        Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
            .unwrap_or_default()
    }

    /// A command of the repository's own (`deploy/slurm/...`), as a user runs it.
    fn run(&self, program: &str, args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
        let o = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .env("COBOT", env!("CARGO_BIN_EXE_cobot"))
            .envs(env.iter().copied())
            .output()
            .unwrap_or_else(|e| panic!("{program}: {e}"));
        assert!(o.status.success(), "{program} {args:?}: {}", text(&o));
        o
    }

    /// Waits until no job of `ids` is queued or running.
    fn wait_gone(&self, ids: &[&str], limit: Duration) {
        let list = ids.join(",");
        wait_for(limit, &format!("jobs {list} to end"), || {
            self.slurm("squeue", &["-h", "-j", &list, "-o", "%i"])
                .trim()
                .is_empty()
        });
    }
}

/// The single-machine sweep the cluster's result must equal, byte for byte.
fn whole(dir: &Path) -> Vec<u8> {
    let path = dir.join("whole.csv");
    let mut a = vec!["sweep", WORLD];
    a.extend(ARGS);
    a.extend(["--quiet", "--csv", path.to_str().unwrap()]);
    let o = cobot(&a);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read(path).unwrap()
}

fn submit_args(out: &Path) -> Vec<String> {
    let mut a = vec![
        out.display().to_string(),
        SHARDS.to_string(),
        WORLD.to_string(),
    ];
    a.extend(ARGS.iter().map(|s| s.to_string()));
    a
}

#[test]
fn a_sweep_on_a_single_node_slurm_cluster_merges_to_the_single_machine_csv() {
    let began = Instant::now();
    let cluster = Cluster::start();
    let started = began.elapsed();
    let scripts = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm");
    let submit = scripts.join("submit.sh").display().to_string();
    let want = whole(&cluster.dir);

    // The docs' recipe: the array of shards and the merge after it.
    let out = cluster.dir.join("run");
    let args = submit_args(&out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = cluster.run(&submit, &args, &[]);
    let ids = String::from_utf8_lossy(&o.stdout).to_string();
    let ids: Vec<&str> = ids.split_whitespace().collect();
    assert_eq!(ids.len(), 2, "{ids:?}");
    let queued = Instant::now();
    cluster.wait_gone(&ids, Duration::from_secs(60));
    let ran = queued.elapsed();
    let merged = std::fs::read(out.join("sweep.csv")).expect("the merge job's sweep.csv");
    assert!(
        merged == want,
        "the merged sweep differs from the single-machine one"
    );

    // One task cancelled before it runs: the merge never runs, `cobot merge`
    // names the missing shard, and the task resubmitted alone completes it.
    let out = cluster.dir.join("cancelled");
    let args = submit_args(&out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = cluster.run(&submit, &args, &[("SBATCH_HOLD", "1")]);
    let ids = String::from_utf8_lossy(&o.stdout).to_string();
    let (array, merge) = ids.trim().split_once(' ').expect("two job ids");
    cluster.run("scancel", &[&format!("{array}_1")], &[]);
    cluster.run("scontrol", &["release", array], &[]);
    cluster.wait_gone(&[array], Duration::from_secs(60));
    wait_for(
        Duration::from_secs(20),
        "the merge to be held by its dependency",
        || {
            cluster
                .slurm("squeue", &["-h", "-j", merge, "-o", "%r"])
                .contains("DependencyNeverSatisfied")
        },
    );
    cluster.run("scancel", &[merge], &[]);
    assert!(
        !out.join("sweep.csv").exists(),
        "the merge ran without shard 1"
    );
    let shard = |k: usize| out.join(format!("shard_{k}.csv")).display().to_string();
    let sweep = out.join("sweep.csv").display().to_string();
    let shards: Vec<String> = (0..SHARDS).filter(|&k| k != 1).map(shard).collect();
    let mut a = vec!["merge", sweep.as_str()];
    a.extend(shards.iter().map(String::as_str));
    let o = cobot(&a);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("shard 1/4 is missing"), "{}", text(&o));
    let mut again = vec!["--parsable", "--array=1"];
    let log = format!("--output={}/logs/again_%A_%a.out", out.display());
    again.push(&log);
    let script = scripts.join("sweep.sbatch").display().to_string();
    again.push(&script);
    again.extend(args.iter().copied());
    let o = cluster.run("sbatch", &again, &[]);
    let id = String::from_utf8_lossy(&o.stdout).trim().to_string();
    cluster.wait_gone(&[&id], Duration::from_secs(60));
    let all: Vec<String> = (0..SHARDS).map(shard).collect();
    let mut a = vec!["merge", sweep.as_str()];
    a.extend(all.iter().map(String::as_str));
    let o = cobot(&a);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read(out.join("sweep.csv")).unwrap() == want);
    eprintln!(
        "Slurm: cluster up in {:.1} s, the array of {SHARDS} shards and the merge in {:.1} s, all in {:.1} s",
        started.as_secs_f64(),
        ran.as_secs_f64(),
        began.elapsed().as_secs_f64()
    );
    let pids: Vec<u32> = cluster.daemons.iter().map(Child::id).collect();
    let dir = cluster.dir.clone();
    drop(cluster);
    assert!(!dir.exists(), "the cluster's folder is left behind");
    for pid in pids {
        assert!(
            !Path::new(&format!("/proc/{pid}/cmdline")).exists()
                || std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| c.is_empty()),
            "daemon {pid} still runs"
        );
    }
}

/// The Kubernetes manifest, which has not run on a cluster here, read as YAML:
/// an Indexed Job whose completions are its shard count, each pod writing the
/// shard of its index, and a merge that reads every shard.
#[test]
fn the_kubernetes_manifest_is_an_indexed_job_whose_merge_reads_every_shard() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/kubernetes/sweep-job.yaml");
    let script =
        "import json, sys, yaml\nprint(json.dumps(list(yaml.safe_load_all(open(sys.argv[1])))))";
    let python = |args: &[&str]| Command::new("python3").args(args).output();
    if !python(&["-c", "import yaml"]).is_ok_and(|o| o.status.success()) {
        let o = python(&["-m", "pip", "install", "-q", "pyyaml"]).expect("python3 and pip");
        assert!(
            o.status.success(),
            "PyYAML could not be installed: {}",
            text(&o)
        );
    }
    let o = python(&["-c", script, path.to_str().unwrap()]).expect("python3");
    assert!(o.status.success(), "{}", text(&o));
    let docs: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (sweep, merge) = (&docs[0], &docs[1]);
    assert_eq!(sweep["kind"], "Job");
    assert_eq!(sweep["spec"]["completionMode"], "Indexed");
    let n = sweep["spec"]["completions"].as_u64().unwrap();
    let pod = &sweep["spec"]["template"]["spec"]["containers"][0];
    assert!(pod["image"].as_str().unwrap().contains("cobot"));
    let command = pod["args"][0].as_str().unwrap();
    assert!(
        command.contains(&format!("--shard \"$JOB_COMPLETION_INDEX/{n}\"")),
        "{command}"
    );
    assert!(command.contains("--csv \"/results/shard_$JOB_COMPLETION_INDEX.csv\""));
    let merging = merge["spec"]["template"]["spec"]["containers"][0]["args"][0]
        .as_str()
        .unwrap();
    assert!(
        merging.starts_with("cobot merge /results/sweep.csv")
            && merging.contains(&format!("seq 0 {}", n - 1))
            && merging.contains("/results/shard_$k.csv"),
        "{merging}"
    );
    // The docs show this file as it is.
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scale.md"))
        .unwrap();
    let manifest = std::fs::read_to_string(&path).unwrap();
    assert!(
        docs.contains(&manifest),
        "docs/scale.md does not show deploy/kubernetes/sweep-job.yaml as it is"
    );
}
