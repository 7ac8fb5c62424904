//! The measured contact-speed limit: the fastest impact of a drop of each
//! size that passed its first contact. The limit falls with D: a finer drop
//! meets the wall with a flatter bottom, closer to a one-dimensional water
//! hammer (docs/stability.md). The table is the file the stability study
//! writes (`contact_speed_limits.csv`, beside this file), built into the binary.

use std::sync::OnceLock;

const TABLE_CSV: &str = include_str!("contact_speed_limits.csv");

/// (D, reduced speed U) rows of a limits file: `#` comments, a header line,
/// then `diameter,reduced_speed` rows in increasing D.
pub fn parse_limits(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut rows = Vec::new();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    match lines.next() {
        Some("diameter,reduced_speed") => {}
        other => return Err(format!("header is {other:?}, not \"diameter,reduced_speed\"")),
    }
    for line in lines {
        let parsed = line
            .split_once(',')
            .and_then(|(d, u)| Some((d.trim().parse::<f64>().ok()?, u.trim().parse::<f64>().ok()?)));
        match parsed {
            Some((d, u)) if rows.last().is_none_or(|&(last, _): &(f64, f64)| d > last) => rows.push((d, u)),
            _ => return Err(format!("row {line:?} is not \"D,U\" with D above the previous row's")),
        }
    }
    if rows.is_empty() {
        return Err("no rows".into());
    }
    Ok(rows)
}

/// The built-in table (empty if the file were malformed: then no warning is given).
pub fn contact_speed_limits() -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    TABLE.get_or_init(|| parse_limits(TABLE_CSV).unwrap_or_default())
}

/// The measured contact-speed limit at drop diameter `d`: interpolated in
/// log D, held at the end values outside the measured range; infinite when
/// no table is built in.
pub fn contact_speed_limit(d: f64) -> f64 {
    let t = contact_speed_limits();
    let (Some(first), Some(last)) = (t.first(), t.last()) else {
        return f64::INFINITY;
    };
    if !(d > first.0) {
        return first.1;
    }
    for w in t.windows(2) {
        let ((d0, u0), (d1, u1)) = (w[0], w[1]);
        if d <= d1 {
            let f = (d / d0).ln() / (d1 / d0).ln();
            return u0 + f * (u1 - u0);
        }
    }
    last.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_table_parses() {
        let t = parse_limits(TABLE_CSV).expect("contact_speed_limits.csv parses");
        assert!(t.len() >= 2, "{t:?}");
        assert_eq!(contact_speed_limits(), t.as_slice());
    }

    #[test]
    fn malformed_tables_are_refused() {
        assert!(parse_limits("d,u\n1,2\n").is_err());
        assert!(parse_limits("diameter,reduced_speed\n2,1\n1,1\n").is_err());
        assert!(parse_limits("diameter,reduced_speed\n2,x\n").is_err());
        assert!(parse_limits("# only a comment\ndiameter,reduced_speed\n").is_err());
    }
}
