//! Replay of a recorded delay-and-loss trace (CSV `t,delay,lost`, one row per packet), read
//! with the `csv` crate (quoted headers and fields, as Wireshark exports them, load).
//!
//! `t` is the send time in **seconds**, `delay` in samples, `lost` is `0`/`1` (or
//! `true`/`false`). Other column names may be chosen (e.g. replay the `tau_sc` column of
//! a `trace.csv`); when no loss column is named, a negative delay means lost. A packet
//! sent at tick `t` takes the row with the largest time `<= t * T_c` (a step function);
//! before the first row the first row applies.
use super::Fate;
use crate::roles::Tick;

/// One row of a replayed trace, time converted to ticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayRow {
    pub tick: Tick,
    pub delay: u32,
    pub lost: bool,
}

/// A recorded trace, sorted by tick.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayTrace {
    rows: Vec<ReplayRow>,
}

/// Why a trace file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{file}: cannot read the trace: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: the trace has no column `{column}` (header: {header})")]
    Column {
        file: String,
        column: String,
        header: String,
    },
    #[error("{file}:{line}: column `{column}`: {reason}")]
    Value {
        file: String,
        line: usize,
        column: String,
        reason: String,
    },
    #[error("{file}: the trace has no rows")]
    Empty { file: String },
}

impl ReplayTrace {
    pub fn from_rows(mut rows: Vec<ReplayRow>) -> Self {
        rows.sort_by_key(|r| r.tick);
        Self { rows }
    }

    pub fn rows(&self) -> &[ReplayRow] {
        &self.rows
    }

    /// Parse CSV text (read with the `csv` crate: quoted fields and headers, as Wireshark
    /// exports them, surrounding spaces trimmed). `lost_column = None`: a negative delay
    /// means lost.
    pub fn parse(
        text: &str,
        file: &str,
        sampling_time: f64,
        time_column: &str,
        delay_column: &str,
        lost_column: Option<&str>,
    ) -> Result<Self, ReplayError> {
        let csv_err = |e: csv::Error| ReplayError::Io {
            file: file.to_string(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()),
        };
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let cols: Vec<String> = rdr
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        if cols.iter().all(|c| c.is_empty()) {
            return Err(ReplayError::Empty {
                file: file.to_string(),
            });
        }
        let header = cols.join(",");
        let find = |c: &str| {
            cols.iter()
                .position(|h| h == c)
                .ok_or_else(|| ReplayError::Column {
                    file: file.to_string(),
                    column: c.to_string(),
                    header: header.clone(),
                })
        };
        let it = find(time_column)?;
        let id = find(delay_column)?;
        let il = lost_column.map(find).transpose()?;
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(csv_err)?;
            if rec.iter().all(str::is_empty) {
                continue;
            }
            let no = rec.position().map_or(0, |p| p.line() as usize);
            let f: Vec<&str> = rec.iter().collect();
            let get = |i: usize, c: &str| {
                f.get(i).copied().ok_or_else(|| ReplayError::Value {
                    file: file.to_string(),
                    line: no,
                    column: c.to_string(),
                    reason: format!("the row has only {} fields", f.len()),
                })
            };
            let bad = |c: &str, reason: String| ReplayError::Value {
                file: file.to_string(),
                line: no,
                column: c.to_string(),
                reason,
            };
            let ts = get(it, time_column)?;
            let t: f64 = ts
                .parse()
                .map_err(|_| bad(time_column, format!("`{ts}` is not a number")))?;
            if !t.is_finite() || t < 0.0 {
                return Err(bad(
                    time_column,
                    format!("time {t} must be finite and >= 0"),
                ));
            }
            let ds = get(id, delay_column)?;
            let d: f64 = ds
                .parse()
                .map_err(|_| bad(delay_column, format!("`{ds}` is not a number")))?;
            if !d.is_finite() || d.fract() != 0.0 {
                return Err(bad(
                    delay_column,
                    format!("delay {d} is not an integer number of samples"),
                ));
            }
            let lost = match il {
                Some(i) => match get(i, lost_column.unwrap_or_default())? {
                    "1" | "true" => true,
                    "0" | "false" => false,
                    other => {
                        return Err(bad(
                            lost_column.unwrap_or_default(),
                            format!("`{other}` is not 0/1/true/false"),
                        ))
                    }
                },
                None => d < 0.0,
            };
            if d < 0.0 && !lost {
                return Err(bad(
                    delay_column,
                    format!("negative delay {d} on a packet not lost"),
                ));
            }
            rows.push(ReplayRow {
                tick: (t / sampling_time).round() as Tick,
                delay: d.max(0.0) as u32,
                lost,
            });
        }
        if rows.is_empty() {
            return Err(ReplayError::Empty {
                file: file.to_string(),
            });
        }
        Ok(Self::from_rows(rows))
    }

    /// Fate of the packet sent at `t`.
    pub fn fate(&self, t: Tick) -> Fate {
        let k = self.rows.partition_point(|r| r.tick <= t);
        let row = self.rows[k.saturating_sub(1)];
        if row.lost {
            Fate::default()
        } else {
            Fate {
                delay: Some(row.delay),
                duplicate: None,
            }
        }
    }

    pub fn max_delay(&self) -> u32 {
        self.rows
            .iter()
            .filter(|r| !r.lost)
            .map(|r| r.delay)
            .max()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wireshark's "Export Packet Dissections as CSV" quotes every header and field.
    #[test]
    fn quoted_headers_and_fields_load() {
        let text = "\"t\",\"delay\",\"lost\"\n\"0.0\",\"3\",\"0\"\n\"0.05\",\"2\",\"1\"\n";
        let tr = ReplayTrace::parse(text, "ws.csv", 0.01, "t", "delay", Some("lost")).unwrap();
        assert_eq!(tr.rows().len(), 2);
        assert_eq!(tr.fate(0).delay, Some(3));
        assert_eq!(tr.fate(5).delay, None);
        // A quoted field may hold the separator.
        let text = "\"No.\",\"t\",\"Info\",\"delay\"\n\"1\",\"0.0\",\"a, b\",\"4\"\n";
        let tr = ReplayTrace::parse(text, "ws.csv", 0.01, "t", "delay", None).unwrap();
        assert_eq!(tr.fate(0).delay, Some(4));
    }

    /// A bad value names the file, the (1-based) line and the column.
    #[test]
    fn bad_value_names_line_and_column() {
        let text = "t,delay\n\n0.0,1\n0.01,x\n";
        let e = ReplayTrace::parse(text, "x.csv", 0.01, "t", "delay", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.csv:4: column `delay`: `x` is not a number"
        );
    }

    #[test]
    fn parses_and_replays_step_function() {
        let text = "t,delay,lost\n0.0,3,0\n0.05,0,1\n0.10,5,0\n";
        let tr = ReplayTrace::parse(text, "x.csv", 0.01, "t", "delay", Some("lost")).unwrap();
        assert_eq!(tr.fate(0).delay, Some(3));
        assert_eq!(tr.fate(4).delay, Some(3));
        assert_eq!(tr.fate(5).delay, None);
        assert_eq!(tr.fate(10).delay, Some(5));
        assert_eq!(tr.fate(99).delay, Some(5));
        assert_eq!(tr.max_delay(), 5);
    }

    #[test]
    fn negative_delay_is_loss_without_lost_column() {
        let text = "t,tau_sc\n0,2\n0.01,-1\n";
        let tr = ReplayTrace::parse(text, "x.csv", 0.01, "t", "tau_sc", None).unwrap();
        assert_eq!(tr.fate(0).delay, Some(2));
        assert_eq!(tr.fate(1).delay, None);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e =
            ReplayTrace::parse("t,delay\n0,abc\n", "f.csv", 0.01, "t", "delay", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:2: column `delay`: `abc` is not a number"
        );
        let e = ReplayTrace::parse("t,d\n", "f.csv", 0.01, "t", "delay", None).unwrap_err();
        assert!(e.to_string().contains("no column `delay`"), "{e}");
        let e =
            ReplayTrace::parse("t,delay\n0,1.5\n", "f.csv", 0.01, "t", "delay", None).unwrap_err();
        assert!(e.to_string().contains("not an integer"), "{e}");
    }
}
