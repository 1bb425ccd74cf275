//! The manifest of a campaign shard (`manifest.json`) and the checks of
//! `netmpc campaign --merge`: the shards must come from one campaign (same runs `K`, shard
//! count, base seed, design and scenario hashes, options and netmpc version), every shard
//! `0..n` exactly once, and each shard must hold exactly its runs (`r % n == i`, with the
//! seed `run_seed(S, r)`), so duplicated, missing or mixed runs are refused.
use crate::campaign::{run_seed, shard_runs, RunRow};
use serde::{Deserialize, Serialize};

/// `manifest.json` of one campaign shard.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// `netmpc` version that ran the shard.
    pub netmpc_version: String,
    /// Runs `K` of the whole campaign.
    pub runs: u64,
    pub shard_index: u64,
    pub shard_count: u64,
    pub base_seed: u64,
    /// The design's `content_hash` when it has one, else `blake3:<hex>` of the file bytes.
    pub design_hash: String,
    /// `blake3:<hex>` of the scenario file bytes.
    pub scenario_hash: String,
    /// Core precision and wire width.
    pub precision: String,
    pub wire: String,
    /// `"none"` (the paper's scheme) or `"predict"` (delay compensation).
    #[serde(default)]
    pub compensation: String,
}

impl Manifest {
    /// Same campaign (every field but the shard index).
    fn same_campaign(&self, o: &Manifest) -> Option<&'static str> {
        if self.netmpc_version != o.netmpc_version {
            Some("netmpc_version")
        } else if self.runs != o.runs {
            Some("runs")
        } else if self.shard_count != o.shard_count {
            Some("shard_count")
        } else if self.base_seed != o.base_seed {
            Some("base_seed")
        } else if self.compensation != o.compensation {
            Some("compensation")
        } else if self.design_hash != o.design_hash {
            Some("design_hash")
        } else if self.scenario_hash != o.scenario_hash {
            Some("scenario_hash")
        } else if self.precision != o.precision {
            Some("precision")
        } else if self.wire != o.wire {
            Some("wire")
        } else {
            None
        }
    }
}

/// One shard to merge: where it came from (for messages), its manifest and its rows.
pub struct Shard {
    pub source: String,
    pub manifest: Manifest,
    pub rows: Vec<RunRow>,
}

/// Check the shards and return all rows in run order, or a clear error.
pub fn merge_shards(shards: &[Shard]) -> Result<Vec<RunRow>, String> {
    let Some(first) = shards.first() else {
        return Err("nothing to merge".into());
    };
    let m0 = &first.manifest;
    for s in &shards[1..] {
        if let Some(f) = m0.same_campaign(&s.manifest) {
            return Err(format!(
                "{} and {} are from different campaigns: manifest field `{f}` differs",
                first.source, s.source
            ));
        }
    }
    let n = m0.shard_count;
    let mut seen: Vec<Option<&str>> = vec![None; n as usize];
    for s in shards {
        let i = s.manifest.shard_index;
        if i >= n {
            return Err(format!("{}: shard {i}/{n} is not a valid shard", s.source));
        }
        if let Some(prev) = seen[i as usize] {
            return Err(format!(
                "shard {i}/{n} given twice ({prev} and {}): its runs would be counted twice",
                s.source
            ));
        }
        seen[i as usize] = Some(&s.source);
    }
    let missing: Vec<String> = (0..n)
        .filter(|i| seen[*i as usize].is_none())
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "missing shard(s) {} of the campaign ({} runs in {n} shards)",
            missing.join(", "),
            m0.runs
        ));
    }
    let mut all = Vec::with_capacity(m0.runs as usize);
    for s in shards {
        let want = shard_runs(m0.runs, s.manifest.shard_index, n);
        let mut got: Vec<u64> = s.rows.iter().map(|r| r.run).collect();
        got.sort_unstable();
        if let Some(w) = got.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("{}: run {} appears more than once", s.source, w[0]));
        }
        if got != want {
            let extra: Vec<String> = got
                .iter()
                .filter(|r| want.binary_search(r).is_err())
                .take(5)
                .map(u64::to_string)
                .collect();
            let miss: Vec<String> = want
                .iter()
                .filter(|r| got.binary_search(r).is_err())
                .take(5)
                .map(u64::to_string)
                .collect();
            return Err(format!(
                "{}: shard {}/{n} should hold {} runs, it holds {} (missing runs: [{}], \
                 runs not of this shard: [{}])",
                s.source,
                s.manifest.shard_index,
                want.len(),
                got.len(),
                miss.join(", "),
                extra.join(", ")
            ));
        }
        for r in &s.rows {
            if r.seed != run_seed(m0.base_seed, r.run) {
                return Err(format!(
                    "{}: run {} has seed {}, not the campaign's run_seed({}, {})",
                    s.source, r.run, r.seed, m0.base_seed, r.run
                ));
            }
        }
        all.extend(s.rows.iter().cloned());
    }
    all.sort_by_key(|r| r.run);
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard(i: u64, n: u64, k: u64) -> Shard {
        let manifest = Manifest {
            netmpc_version: "0.1.0".into(),
            runs: k,
            shard_index: i,
            shard_count: n,
            base_seed: 1,
            design_hash: "blake3:aa".into(),
            scenario_hash: "blake3:bb".into(),
            precision: "f64".into(),
            wire: "f32".into(),
            compensation: "predict".into(),
        };
        let rows = shard_runs(k, i, n)
            .into_iter()
            .map(|r| RunRow {
                run: r,
                seed: run_seed(1, r),
                ..Default::default()
            })
            .collect();
        Shard {
            source: format!("s{i}"),
            manifest,
            rows,
        }
    }

    #[test]
    fn complete_shards_merge() {
        let rows = merge_shards(&[shard(1, 2, 5), shard(0, 2, 5)]).unwrap();
        assert_eq!(
            rows.iter().map(|r| r.run).collect::<Vec<_>>(),
            [0, 1, 2, 3, 4]
        );
    }

    #[test]
    fn duplicates_missing_and_mixed_are_refused() {
        let e = merge_shards(&[shard(0, 2, 5), shard(0, 2, 5), shard(1, 2, 5)]).unwrap_err();
        assert!(e.contains("given twice"), "{e}");
        let e = merge_shards(&[shard(0, 3, 6), shard(2, 3, 6)]).unwrap_err();
        assert!(e.contains("missing shard(s) 1/3"), "{e}");
        let mut b = shard(1, 2, 5);
        b.manifest.scenario_hash = "blake3:cc".into();
        let e = merge_shards(&[shard(0, 2, 5), b]).unwrap_err();
        assert!(e.contains("scenario_hash"), "{e}");
        let mut d = shard(1, 2, 5);
        let r = d.rows[0].clone();
        d.rows.push(r);
        let e = merge_shards(&[shard(0, 2, 5), d]).unwrap_err();
        assert!(e.contains("more than once"), "{e}");
        let mut t = shard(1, 2, 5);
        t.rows.pop();
        let e = merge_shards(&[shard(0, 2, 5), t]).unwrap_err();
        assert!(e.contains("missing runs: [3]"), "{e}");
        let mut w = shard(1, 2, 5);
        w.rows[0].seed ^= 1;
        let e = merge_shards(&[shard(0, 2, 5), w]).unwrap_err();
        assert!(e.contains("seed"), "{e}");
    }
}
