//! `pacc recover RUN_DIR`: makes the `run.mcap` of a recorder killed outright (no summary, its
//! last chunk still open) readable by every MCAP reader. The messages before the open chunk,
//! at most the last simulated second short of the run, are rewritten with an index and a
//! summary; the original is kept beside it as `run.mcap.partial`.

use anyhow::{Context, Result};
use std::path::Path;

/// What a recovery found.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// Messages kept.
    pub messages: u64,
    /// Log time of the last one kept (s).
    pub last_s: f64,
    /// Whether the file was already complete (then left as it was).
    pub was_complete: bool,
}

/// Recovers `<run>/run.mcap` in place.
pub fn recover(run: &Path) -> Result<Recovered> {
    let path = run.join("run.mcap");
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut messages = Vec::new();
    let mut broken = false;
    for m in mcap::MessageStream::new(&bytes).context("not an MCAP file")? {
        match m {
            Ok(m) => messages.push(m),
            Err(_) => {
                broken = true;
                break;
            }
        }
    }
    let complete = !broken && mcap::Summary::read(&bytes).ok().flatten().is_some();
    let last_s = messages.last().map_or(0.0, |m| m.log_time as f64 * 1e-9);
    if complete {
        return Ok(Recovered {
            messages: messages.len() as u64,
            last_s,
            was_complete: true,
        });
    }
    let tmp = run.join("run.mcap.recovering");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?,
    ))?;
    for m in &messages {
        w.write(m)?;
    }
    w.finish()?;
    drop(w);
    std::fs::rename(&path, run.join("run.mcap.partial"))?;
    std::fs::rename(&tmp, &path)?;
    Ok(Recovered {
        messages: messages.len() as u64,
        last_s,
        was_complete: false,
    })
}
