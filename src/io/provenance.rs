//! `OUT/provenance.toml`: what made a run's output. Written by the root rank
//! when a run starts writing output, and rewritten by a restart: the crate
//! version, the git commit of the build (`build.rs`; `-dirty` when the tree
//! had uncommitted changes, "unknown" outside git), the rank and thread
//! counts, the command line, the date (UTC, RFC 3339) and the host name.
//! None of it enters a snapshot, whose files stay identical on any rank
//! count and any day.

use serde::Serialize;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// The crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The git commit the binary was built from (`build.rs`).
pub const COMMIT: &str = env!("DROPMPI_COMMIT");
/// The file name in the output directory.
pub const FILE: &str = "provenance.toml";

/// The contents of `provenance.toml`.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    pub version: String,
    pub commit: String,
    pub ranks: u64,
    /// Threads per rank (`decomposition.threads`).
    pub threads: u64,
    /// The program and its arguments.
    pub command: Vec<String>,
    pub date: String,
    pub host: String,
}

impl Provenance {
    /// This process's provenance, for a run on `ranks` ranks of `threads` threads.
    pub fn now(ranks: u64, threads: u64) -> Provenance {
        Provenance {
            version: VERSION.to_string(),
            commit: COMMIT.to_string(),
            ranks,
            threads,
            command: std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect(),
            date: rfc3339(SystemTime::now()),
            host: host_name(),
        }
    }
}

/// Write `dir/provenance.toml` (root rank only).
pub fn write(dir: &Path, ranks: u64, threads: u64) -> Result<(), String> {
    let path = dir.join(FILE);
    let body = toml::to_string(&Provenance::now(ranks, threads))
        .map_err(|e| format!("cannot serialise the provenance: {e}"))?;
    let header = "# What made this output: written when the run started (rewritten by a restart).\n";
    std::fs::write(&path, format!("{header}{body}")).map_err(|e| format!("{}: {e}", path.display()))
}

/// The host name (`gethostname`), "unknown" when it cannot be read.
pub fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is writable for its length; gethostname writes at
    // most that many bytes (possibly without a NUL when truncated).
    let status = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if status != 0 {
        return "unknown".to_string();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match String::from_utf8_lossy(&buf[..end]).into_owned() {
        s if s.is_empty() => "unknown".to_string(),
        s => s,
    }
}

/// A time as UTC in RFC 3339, to the second: `2024-03-01T12:34:56Z`.
pub fn rfc3339(t: SystemTime) -> String {
    let secs = match t.duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_secs() as i64,
        Err(e) => -(e.duration().as_secs() as i64) - i64::from(e.duration().subsec_nanos() > 0),
    };
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// The proleptic Gregorian date (year, month 1..=12, day 1..=31) of a day
/// count since 1970-01-01 (H. Hinnant's `civil_from_days`).
pub fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097); // [0, 146096]
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365; // [0, 399]
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100); // [0, 365]
    let mp = (5 * doy + 2) / 153; // [0, 11], March first
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
        assert_eq!(civil_from_days(31 + 28), (1970, 3, 1));
        assert_eq!(civil_from_days(10_957), (2000, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(19_782), (2024, 2, 29));
        assert_eq!(civil_from_days(-719_468), (0, 3, 1));
        // Consecutive days: the day advances by one or the month turns over.
        let mut last = civil_from_days(-800_000);
        for z in -799_999..800_000 {
            let next = civil_from_days(z);
            let (y, m, d) = last;
            assert!(
                next == (y, m, d + 1) || (next.2 == 1 && (next == (y, m + 1, 1) || next == (y + 1, 1, 1))),
                "{last:?} -> {next:?}"
            );
            last = next;
        }
    }

    #[test]
    fn rfc3339_times() {
        assert_eq!(rfc3339(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        assert_eq!(
            rfc3339(UNIX_EPOCH + Duration::from_secs(1_709_210_096)),
            "2024-02-29T12:34:56Z"
        );
        assert_eq!(rfc3339(UNIX_EPOCH - Duration::from_secs(1)), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn provenance_has_every_key() {
        let text = toml::to_string(&Provenance::now(3, 2)).unwrap();
        let t: toml::Table = text.parse().unwrap();
        for key in ["version", "commit", "ranks", "threads", "command", "date", "host"] {
            assert!(t.contains_key(key), "{key} in {text}");
        }
        assert_eq!(t["ranks"].as_integer(), Some(3));
        assert_eq!(t["threads"].as_integer(), Some(2));
    }
}
