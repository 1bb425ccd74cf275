//! What ran: the provenance block of `summary.json` and `campaign.json` (docs/scenario-format.md,
//! "Outputs"). The CLI fills it (it hashes the files); this module only holds the data.
use serde::{Deserialize, Serialize};

/// Schema name of `summary.json`.
pub const SUMMARY_SCHEMA: &str = "netmpc.summary";
/// Schema name of `campaign.json`.
pub const CAMPAIGN_SCHEMA: &str = "netmpc.campaign";
/// Version of both schemas. 2: provenance block, `runs.csv`/`trace.csv` without
/// sentinels (empty fields), `trace.csv` with the sample column `k` and `set_index`.
pub const SCHEMA_VERSION: u32 = 2;

/// The machine a result was computed on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    pub hostname: String,
    /// `std::env::consts::OS` and `ARCH`.
    pub os: String,
    pub arch: String,
    /// The CPU model (`/proc/cpuinfo`), empty when unknown.
    pub cpu: String,
    /// Logical CPUs available to the process.
    pub cpus: u64,
}

impl Machine {
    /// The machine this process runs on.
    pub fn this() -> Self {
        let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
        let cpu = read("/proc/cpuinfo")
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
            .unwrap_or_default();
        Self {
            hostname: read("/proc/sys/kernel/hostname").trim().to_string(),
            os: std::env::consts::OS.into(),
            arch: std::env::consts::ARCH.into(),
            cpu,
            cpus: std::thread::available_parallelism().map_or(0, |n| n.get() as u64),
        }
    }
}

/// The provenance of one result file: enough to reproduce it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `netmpc` version (`CARGO_PKG_VERSION`) that wrote the file.
    pub netmpc_version: String,
    /// The command (`simulate`, `campaign`, ...).
    pub command: String,
    /// The design file as given, the sha256 of its bytes (`sha256:<hex>`) and its
    /// recomputed content hash (`netmpc_artifact::load::LoadRecord::content_hash`).
    pub design_file: String,
    pub design_sha256: String,
    pub design_content_hash: String,
    /// The scenario file as given, its `name` and the sha256 of its bytes.
    pub scenario_file: String,
    pub scenario_name: String,
    pub scenario_sha256: String,
    /// The seed of every run in this file (one for `simulate`).
    pub seeds: Vec<u64>,
    /// Campaign base seed `S` (absent for `simulate`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub base_seed: Option<u64>,
    /// Number of runs `K` over all shards (1 for `simulate`).
    pub runs: u64,
    /// `i/n` (`0/1` when not sharded).
    pub shard: String,
    pub machine: Machine,
    /// Seconds since the Unix epoch when the file was written.
    pub created_unix_s: u64,
}
