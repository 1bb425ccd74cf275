//! Filling the provenance block of the result files (`netmpc_sim::provenance`,
//! docs/scenario-format.md "Outputs"): sha256 of the design and scenario files, the seeds, the
//! version and the machine.
use anyhow::Context;
use netmpc_sim::provenance::{Machine, Provenance};
use sha2::{Digest, Sha256};
use std::path::Path;

/// `sha256:<hex>` of a file's bytes.
pub fn sha256_file(p: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
    Ok(sha256_bytes(&bytes))
}

/// `sha256:<hex>` of bytes.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    let mut s = String::with_capacity(7 + 64);
    s.push_str("sha256:");
    for b in d {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// What a command ran on.
pub struct Inputs<'a> {
    pub command: &'a str,
    pub design: &'a Path,
    pub design_content_hash: &'a str,
    pub scenario: &'a Path,
    pub scenario_name: &'a str,
}

/// The provenance of a result of `inputs` over `seeds` (`runs` over all shards, shard
/// `i/n`, campaign base seed).
pub fn provenance(
    inputs: &Inputs,
    seeds: Vec<u64>,
    base_seed: Option<u64>,
    runs: u64,
    shard: (u64, u64),
) -> anyhow::Result<Provenance> {
    Ok(Provenance {
        netmpc_version: env!("CARGO_PKG_VERSION").into(),
        command: inputs.command.into(),
        design_file: inputs.design.display().to_string(),
        design_sha256: sha256_file(inputs.design)?,
        design_content_hash: inputs.design_content_hash.into(),
        scenario_file: inputs.scenario.display().to_string(),
        scenario_name: inputs.scenario_name.into(),
        scenario_sha256: sha256_file(inputs.scenario)?,
        seeds,
        base_seed,
        runs,
        shard: format!("{}/{}", shard.0, shard.1),
        machine: Machine::this(),
        created_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn sha256_of_abc_is_the_fips_vector() {
        // FIPS 180-2, appendix B.1.
        assert_eq!(
            super::sha256_bytes(b"abc"),
            "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
