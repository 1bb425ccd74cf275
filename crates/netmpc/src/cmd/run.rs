//! `netmpc run`: plant, controller and two impairment relays as separate processes on
//! loopback, for a bounded time, with the simulator's outputs (docs/network.md, "One
//! command").
//!
//! Start-up: the relays start first on ephemeral ports (their destinations are filled in
//! later through a file), then the nodes; each child reports its bound address in a ready
//! file, and `DIR/nodes.json` is written as soon as all four are up. The plant is the
//! time master; tick 0 is `--preroll` wall seconds after all four are up (`netmpc run`
//! then writes it to `DIR/nodes/epoch`, which the relays and the plant wait for), which
//! leaves time for the controller's clock sync (the relays pass traffic unimpaired before
//! tick 0).
//!
//! Outputs in `DIR`: `nodes.json`, `key` (unless `--insecure-no-auth`), `trace.csv` and
//! `summary.json` in the simulator's format (`summary.json` adds `nodes` with every
//! node's and relay's packet counters, `clock` with the offset/RTT estimates and `udp`
//! with the run settings), and the raw logs in `DIR/nodes/`.
use crate::cmd::compensation::{scenario_ncs, CompensationArgs};
use anyhow::{bail, Context};
use netmpc_net::clock::NodeClock;
use netmpc_net::node::log::{read_rows, ControllerRow, PlantRow};
use netmpc_net::node::merge::{merge, MergeConfig};
use netmpc_net::{ready, shutdown, Counters, Key};
use netmpc_sim::output::TraceWriter;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    pub design: PathBuf,
    #[command(flatten)]
    pub comp: CompensationArgs,
    #[arg(long)]
    pub scenario: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Plant seconds to run (default and maximum: the scenario's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Speed-up over real time (tick = T_c / speed).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Use this key file instead of generating DIR/key.
    #[arg(long, conflicts_with = "insecure_no_auth")]
    pub key: Option<PathBuf>,
    /// Run without packet authentication.
    #[arg(long)]
    pub insecure_no_auth: bool,
    /// Wall seconds between the moment every process is up and tick 0 (clock sync).
    #[arg(long, default_value_t = 2.0)]
    pub preroll: f64,
    /// Kill the controller (SIGKILL) at START and restart it at END (plant seconds).
    #[arg(long, value_name = "START:END")]
    pub kill_controller: Option<String>,
    /// Extra outage on the sensor-to-controller relay (plant seconds); repeatable.
    #[arg(long, value_name = "START:END")]
    pub outage_sc: Vec<String>,
    /// Extra outage on the controller-to-actuator relay (plant seconds); repeatable.
    #[arg(long, value_name = "START:END")]
    pub outage_ca: Vec<String>,
    /// Samples without a command before the plant's zero fallback (default: the MATI).
    #[arg(long)]
    pub hold_limit: Option<u64>,
    /// Use the design even if its load checks fail (passed on to every node); recorded
    /// as `design_check` in summary.json.
    #[arg(long)]
    pub unverified: bool,
    /// Passed on to the controller node: rehearse each step this many microseconds
    /// before its deadline (warm caches; 0: never, the default).
    #[arg(long, default_value_t = 0)]
    pub rehearse_us: u32,
}

struct Proc {
    name: String,
    args: Vec<String>,
    child: Child,
    ready: PathBuf,
}

fn spawn(exe: &Path, dir: &Path, name: &str, args: Vec<String>) -> anyhow::Result<Proc> {
    let logs = dir.join("nodes");
    let tag = format!(
        "{name}-{}",
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_micros())
            .unwrap_or(0)
    );
    let out = std::fs::File::create(logs.join(format!("{tag}.out")))?;
    let err = std::fs::File::create(logs.join(format!("{tag}.err")))?;
    let ready = logs.join(format!("{tag}.ready"));
    let mut full = args.clone();
    full.push("--ready-file".into());
    full.push(ready.display().to_string());
    let child = Command::new(exe)
        .args(&full)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .with_context(|| format!("starting the {name} process"))?;
    Ok(Proc {
        name: name.into(),
        args,
        child,
        ready,
    })
}

fn wait_ready(p: &mut Proc, timeout: Duration) -> anyhow::Result<Value> {
    let t0 = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(&p.ready) {
            if let Ok(v) = serde_json::from_str::<Value>(&text) {
                return Ok(v);
            }
        }
        if let Some(st) = p.child.try_wait()? {
            bail!("the {} process exited before it was ready ({st})", p.name);
        }
        if t0.elapsed() > timeout {
            bail!("the {} process was not ready after {:?}", p.name, timeout);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn stop(p: &mut Proc, grace: Duration) {
    if p.child.try_wait().ok().flatten().is_some() {
        return;
    }
    shutdown::terminate(p.child.id());
    let t0 = Instant::now();
    while t0.elapsed() < grace {
        if p.child.try_wait().ok().flatten().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = p.child.kill();
    let _ = p.child.wait();
}

fn addr_of(v: &Value) -> String {
    v["addr"].as_str().unwrap_or_default().to_string()
}

fn read_counters(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn parse_interval(s: &str) -> anyhow::Result<(f64, f64)> {
    let o = netmpc_net::relay::spec::Outage::parse(s)?;
    Ok((o.start, o.end))
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    shutdown::install();
    anyhow::ensure!(
        a.speed.is_finite() && a.speed > 0.0,
        "--speed must be positive"
    );
    let netmpc_design::load::LoadedDesign {
        artifact: design,
        record: design_check,
    } = super::load_design(&a.design, a.unverified)?;
    let sc = netmpc_sim::scenario::load_scenario(&a.scenario)?;
    // The NCS options of the run: the scenario's, overridden by the command line.
    let ncs = a.comp.resolve_over(scenario_ncs(&sc));
    let tc = design.model.sampling_time;
    let duration = a.duration.unwrap_or(sc.duration).min(sc.duration);
    let steps = (duration / tc).round() as u64;
    anyhow::ensure!(steps > 0, "the run is shorter than one sample");
    anyhow::ensure!(
        steps <= netmpc_sim::limits::MAX_STEPS,
        "{}: duration {duration} s is {steps} samples, more than the limit of {} (docs/guarantees.md)",
        a.scenario.display(),
        netmpc_sim::limits::MAX_STEPS
    );
    let seed = a.seed.unwrap_or(sc.seed);
    let kill = a
        .kill_controller
        .as_deref()
        .map(parse_interval)
        .transpose()?;
    for s in a.outage_sc.iter().chain(&a.outage_ca) {
        parse_interval(s)?;
    }
    let dir = &a.out;
    // Logs and counters of an earlier run in the same directory must not be merged.
    let _ = std::fs::remove_dir_all(dir.join("nodes"));
    // Removed again (when still empty) if the command fails.
    let out_dir = netmpc_design::fsio::DirGuard::create(&dir.join("nodes"))
        .with_context(|| format!("creating {}", dir.display()))?;
    let auth_args: Vec<String> = if a.insecure_no_auth {
        vec!["--insecure-no-auth".into()]
    } else {
        let kp = match &a.key {
            Some(k) => k.clone(),
            None => {
                let kp = dir.join("key");
                Key::random()
                    .save(&kp)
                    .with_context(|| format!("writing {}", kp.display()))?;
                kp
            }
        };
        Key::load(&kp)?;
        vec!["--key".into(), kp.display().to_string()]
    };
    let exe = std::env::current_exe().context("locating the netmpc executable")?;
    let clock = NodeClock::new();
    let tick_ns = netmpc_net::clock::TimeBase::tick_ns_for(tc, a.speed);
    let s = |v: &dyn ToString| v.to_string();
    let design_s = a.design.display().to_string();
    let scen_s = a.scenario.display().to_string();
    let nodes_dir = dir.join("nodes");
    let to_sc = nodes_dir.join("relay-sc.to");
    let to_ca = nodes_dir.join("relay-ca.to");
    // Tick 0, written once every process is up (relays and plant read it from here).
    let epoch_file = nodes_dir.join("epoch");
    for f in [&to_sc, &to_ca, &epoch_file] {
        let _ = std::fs::remove_file(f);
    }
    let relay_args = |link: &str, to: &Path, outages: &[String]| {
        let mut v = vec![
            s(&"relay"),
            s(&"--from"),
            s(&"127.0.0.1:0"),
            s(&"--to-file"),
            to.display().to_string(),
            s(&"--design"),
            design_s.clone(),
            s(&"--scenario"),
            scen_s.clone(),
            s(&"--link"),
            s(&link),
            s(&"--seed"),
            s(&seed),
            s(&"--speed"),
            s(&a.speed),
            s(&"--epoch-file"),
            epoch_file.display().to_string(),
            s(&"--counters"),
            nodes_dir
                .join(format!("counters-relay-{link}.json"))
                .display()
                .to_string(),
        ];
        for o in outages {
            v.push("--outage".into());
            v.push(o.clone());
        }
        if a.unverified {
            v.push("--unverified".into());
        }
        v
    };
    let mut procs: Vec<Proc> = Vec::new();
    let result = (|| -> anyhow::Result<(Value, i64, Vec<Proc>)> {
        let mut rsc = spawn(
            &exe,
            dir,
            "relay_sc",
            relay_args("sc", &to_sc, &a.outage_sc),
        )?;
        let mut rca = spawn(
            &exe,
            dir,
            "relay_ca",
            relay_args("ca", &to_ca, &a.outage_ca),
        )?;
        let t = Duration::from_secs(30);
        let vsc = wait_ready(&mut rsc, t)?;
        let vca = wait_ready(&mut rca, t)?;
        let mut plant_args = vec![
            s(&"node"),
            s(&"plant"),
            s(&"--design"),
            design_s.clone(),
            s(&"--scenario"),
            scen_s.clone(),
            s(&"--listen"),
            s(&"127.0.0.1:0"),
            s(&"--controller"),
            addr_of(&vsc),
            s(&"--speed"),
            s(&a.speed),
            s(&"--duration"),
            s(&duration),
            s(&"--epoch-file"),
            epoch_file.display().to_string(),
            s(&"--seed"),
            s(&seed),
            s(&"--out"),
            nodes_dir.display().to_string(),
        ];
        if let Some(h) = a.hold_limit {
            plant_args.extend([s(&"--hold-limit"), s(&h)]);
        }
        let comp = CompensationArgs::flags(&ncs);
        plant_args.extend(comp.iter().cloned());
        plant_args.extend(auth_args.iter().cloned());
        if a.unverified {
            plant_args.push("--unverified".into());
        }
        let mut ctrl_args = vec![
            s(&"node"),
            s(&"controller"),
            s(&"--design"),
            design_s.clone(),
            s(&"--listen"),
            s(&"127.0.0.1:0"),
            s(&"--plant"),
            addr_of(&vca),
            s(&"--precision"),
            s(&match sc.precision {
                netmpc_sim::scenario::Precision::F32 => "f32",
                netmpc_sim::scenario::Precision::F64 => "f64",
            }),
            s(&"--out"),
            nodes_dir.display().to_string(),
            s(&"--rehearse-us"),
            s(&a.rehearse_us),
        ];
        ctrl_args.extend(comp.iter().cloned());
        ctrl_args.extend(auth_args.iter().cloned());
        if a.unverified {
            ctrl_args.push("--unverified".into());
        }
        let mut plant = spawn(&exe, dir, "plant", plant_args)?;
        let mut ctrl = spawn(&exe, dir, "controller", ctrl_args)?;
        let vp = wait_ready(&mut plant, t)?;
        let vc = wait_ready(&mut ctrl, t)?;
        ready::write_atomic(&to_sc, addr_of(&vc).as_bytes())?;
        ready::write_atomic(&to_ca, addr_of(&vp).as_bytes())?;
        // The preroll counts from here: loading the design in four processes (about a
        // second each on a slow 2-core machine) no longer delays the controller's clock
        // sync past tick 0.
        let epoch = clock.now_ns() + (a.preroll.max(0.2) * 1e9) as i64;
        ready::write_atomic(&epoch_file, epoch.to_string().as_bytes())?;
        let nodes = json!({
            "plant": {"addr": addr_of(&vp), "pid": vp["pid"], "sends_to": addr_of(&vsc)},
            "controller": {"addr": addr_of(&vc), "pid": vc["pid"], "sends_to": addr_of(&vca)},
            "relay_sc": {"addr": addr_of(&vsc), "pid": vsc["pid"], "forwards_to": addr_of(&vc)},
            "relay_ca": {"addr": addr_of(&vca), "pid": vca["pid"], "forwards_to": addr_of(&vp)},
            "epoch_unix_ns": epoch,
            "tick_ns": tick_ns,
            "speed": a.speed,
            "steps": steps,
            "authenticated": !a.insecure_no_auth,
        });
        ready::write_atomic(
            &dir.join("nodes.json"),
            (serde_json::to_string_pretty(&nodes)? + "\n").as_bytes(),
        )?;
        Ok((nodes, epoch, vec![rsc, rca, plant, ctrl]))
    })();
    let (mut nodes, epoch, started) = match result {
        Ok(v) => v,
        Err(e) => {
            for p in procs.iter_mut() {
                stop(p, Duration::from_secs(2));
            }
            return Err(e);
        }
    };
    procs = started;
    out_dir.keep();
    // Supervise: wait for the plant to finish its samples; apply the controller fault.
    let wall_of = |plant_s: f64| epoch + (plant_s / a.speed * 1e9) as i64;
    let deadline = wall_of(duration) + 20_000_000_000 + (a.preroll * 1e9) as i64;
    let mut restarts = 0u32;
    let mut killed = false;
    let plant_status = loop {
        let now = clock.now_ns();
        if let Some((k0, k1)) = kill {
            if !killed && restarts == 0 && now >= wall_of(k0) {
                let _ = procs[3].child.kill();
                let _ = procs[3].child.wait();
                killed = true;
            }
            if killed && now >= wall_of(k1) {
                // The restarted controller binds the port it had (its configured
                // address, which the relay in front of it forwards to).
                let mut args = procs[3].args.clone();
                if let Some(i) = args.iter().position(|x| x == "--listen") {
                    args[i + 1] = nodes["controller"]["addr"]
                        .as_str()
                        .unwrap_or("127.0.0.1:0")
                        .to_string();
                }
                let mut c = spawn(&exe, dir, "controller", args)?;
                let v = wait_ready(&mut c, Duration::from_secs(30))?;
                if addr_of(&v) != nodes["controller"]["addr"].as_str().unwrap_or("") {
                    ready::write_atomic(&to_sc, addr_of(&v).as_bytes())?;
                    nodes["controller"]["addr"] = json!(addr_of(&v));
                }
                nodes["controller"]["pid"] = v["pid"].clone();
                procs[3] = c;
                killed = false;
                restarts += 1;
            }
        }
        if let Some(st) = procs[2].child.try_wait()? {
            break Some(st);
        }
        if shutdown::requested() || now > deadline {
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    if plant_status.is_none() {
        stop(&mut procs[2], Duration::from_secs(5));
    }
    for i in [3, 0, 1] {
        stop(&mut procs[i], Duration::from_secs(5));
    }
    // A failed (e.g. killed) plant: still merge what its log holds, marked incomplete.
    let plant_failed = plant_status.filter(|st| !st.success()).map(|st| {
        format!(
            "the plant process failed ({st}); see {}",
            nodes_dir.display()
        )
    });
    let incomplete = plant_failed.clone().or_else(|| {
        plant_status
            .is_none()
            .then(|| "the run was interrupted before the plant finished".to_string())
    });
    let marker = dir.join(netmpc_design::fsio::INCOMPLETE);
    match &incomplete {
        Some(why) => netmpc_design::fsio::write_atomic(
            &marker,
            format!("this directory does not hold a complete run: {why}\n").as_bytes(),
        )?,
        None => {
            let _ = std::fs::remove_file(&marker);
        }
    }
    // Merge the logs into the simulator's outputs.
    let plant_rows: Vec<PlantRow> = read_rows(&nodes_dir.join("plant.jsonl"))
        .with_context(|| "reading the plant log".to_string())?;
    let ctrl_rows: Vec<ControllerRow> =
        read_rows(&nodes_dir.join("controller.jsonl")).unwrap_or_default();
    let n = design.model.vertices[0].phi.nrows();
    let m = design.model.vertices[0].g.ncols();
    let net = &design.model.network;
    let cfg = MergeConfig {
        scheme: "ncs-mpc".into(),
        seed,
        sampling_time: tc,
        data_loss_age: net.mati.saturating_sub(net.tau_c_max),
        n,
        m,
        // The countdown: escapes are its claims failing on the true window, as in the
        // simulator (netmpc_sim::window_check).
        window: (ncs.compensation == netmpc_core::predict::Compensation::Window)
            .then_some(design.dd.window.as_ref())
            .flatten()
            .map(|w| (w.h as usize, w.sets.clone())),
    };
    let mut w = TraceWriter::create(&dir.join("trace.csv"), n, m, tc)?;
    let mut summary = merge(&cfg, &plant_rows, &ctrl_rows, Some(&mut w))?;
    super::record_udp_run(&mut summary, &ncs, design_check, &sc, &design)?;
    w.commit()?;
    // Split the command bits as `netmpc simulate` does (the header part here includes
    // the 16-byte tag).
    let tag_len = if a.insecure_no_auth {
        0
    } else {
        netmpc_net::mac::TAG_LEN as u8
    };
    let h = netmpc_core::codec::EncodeOptions::default()
        .seq(Some(0))
        .header(netmpc_core::codec::Kind::Command, m.min(255) as u8, tag_len);
    if summary.max_datagram_bits == 8 * h.packet_bytes() as u64 {
        let frac = h.payload_bits() as f64 / (8 * h.packet_bytes()) as f64;
        summary.payload_bits_per_step = Some(summary.bits_per_step * frac);
        summary.header_bits_per_step = Some(summary.bits_per_step * (1.0 - frac));
    }
    // Counters: the controller's lifetimes are summed; their clock estimates listed.
    let mut ctrl_total = Counters::default();
    let mut clocks = Vec::new();
    for e in std::fs::read_dir(&nodes_dir)?.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with("counters-controller-") && name.ends_with(".json") {
            if let Some(mut v) = read_counters(&e.path()) {
                if let Some(c) = v.as_object_mut().and_then(|o| o.remove("clock")) {
                    clocks.push(c);
                }
                if let Ok(c) = serde_json::from_value::<Counters>(v) {
                    add_counters(&mut ctrl_total, &c);
                }
            }
        }
    }
    let offline = summary
        .controller_branches
        .get("offline")
        .copied()
        .unwrap_or(0);
    let mut sv = serde_json::to_value(&summary)?;
    let counters = json!({
        "plant": read_counters(&nodes_dir.join("counters-plant.json")),
        "controller": ctrl_total,
        "relay_sc": read_counters(&nodes_dir.join("counters-relay-sc.json")),
        "relay_ca": read_counters(&nodes_dir.join("counters-relay-ca.json")),
    });
    if let Some(o) = sv.as_object_mut() {
        o.insert("nodes".into(), counters);
        o.insert("clock".into(), json!(clocks));
        o.insert(
            "udp".into(),
            json!({
                "speed": a.speed,
                "tick_ns": tick_ns,
                "steps_planned": steps,
                "authenticated": !a.insecure_no_auth,
                "controller_restarts": restarts,
                "controller_offline_steps": offline,
                "plant_completed": plant_status.is_some_and(|st| st.success()),
            }),
        );
        if let Some(why) = &incomplete {
            o.insert("incomplete".into(), json!(why));
        }
    }
    netmpc_design::fsio::write_atomic(
        &dir.join("summary.json"),
        (serde_json::to_string_pretty(&sv)? + "\n").as_bytes(),
    )?;
    nodes["clock"] = json!(clocks);
    ready::write_atomic(
        &dir.join("nodes.json"),
        (serde_json::to_string_pretty(&nodes)? + "\n").as_bytes(),
    )?;
    outln!(
        "netmpc run: {} samples, iae {:.4}, input violations {}, data-loss steps {}, \
         controller offline {} -> {}",
        summary.steps,
        summary.iae,
        summary.input_violations,
        summary.data_loss_steps,
        offline,
        dir.display()
    );
    if let Some(why) = plant_failed {
        bail!(
            "{why} (summary.json holds the {} logged samples, marked incomplete)",
            summary.steps
        );
    }
    if plant_status.is_none() {
        bail!("the run was interrupted before the plant finished");
    }
    Ok(ExitCode::SUCCESS)
}

fn add_counters(total: &mut Counters, c: &Counters) {
    total.sent += c.sent;
    total.received += c.received;
    total.late += c.late;
    total.stale += c.stale;
    total.duplicate += c.duplicate;
    for (k, v) in &c.extra {
        total.add(k, *v);
    }
    for (k, v) in &c.rejected {
        total.reject_n(k, *v);
    }
}
