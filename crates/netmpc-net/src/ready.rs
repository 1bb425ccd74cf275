//! How a node or relay announces that it is up: one JSON line on stdout
//! (`{"ready":"<role>","addr":"127.0.0.1:PORT","pid":N}`) and, when asked, the same
//! object written atomically to a ready file (`netmpc_artifact::fsio::write_atomic`), which
//! `netmpc run` polls to build `nodes.json`.
use std::io::Write;
use std::net::SocketAddr;
use std::path::Path;

/// Announce `role` listening on `addr`, with extra fields.
pub fn announce(
    role: &str,
    addr: SocketAddr,
    extra: serde_json::Value,
    ready_file: Option<&Path>,
) -> std::io::Result<()> {
    let mut v = serde_json::json!({
        "ready": role,
        "addr": addr.to_string(),
        "pid": std::process::id(),
    });
    if let (Some(o), serde_json::Value::Object(e)) = (v.as_object_mut(), extra) {
        o.extend(e);
    }
    let line = v.to_string();
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{line}")?;
        out.flush()?;
    }
    if let Some(p) = ready_file {
        write_atomic(p, line.as_bytes())?;
    }
    Ok(())
}

/// The value written to `path` (by [`write_atomic`], so never half-written), parsed
/// after trimming; `None` while the file does not exist or does not parse.
pub fn read_value<T: std::str::FromStr>(path: &Path) -> Option<T> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// Write a file atomically (`netmpc_artifact::fsio::write_atomic`: exclusive temporary file
/// under a random name, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    netmpc_artifact::fsio::write_atomic(path, bytes)
}

/// [`write_atomic`] without `fsync` (`netmpc_artifact::fsio::write_atomic_unsynced`): for
/// snapshots inside a real-time loop.
pub fn write_atomic_unsynced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    netmpc_artifact::fsio::write_atomic_unsynced(path, bytes)
}
