//! Scenes: the TOML schema, its validation, units, and the initial particles.
//!
//! Bad input never panics: every problem becomes one `SceneError` line naming
//! the file, the key, what is wrong and what is allowed (exit code 2).

pub mod contact_angle;
pub mod init;
pub mod schema;
pub mod units;
pub mod validate;
pub mod wall;

pub use schema::Scene;
use std::fmt;

/// A problem with a scene: which key, what is wrong, what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub file: String,
    pub key: String,
    pub message: String,
    pub allowed: String,
}

impl SceneError {
    pub fn new(key: &str, message: &str, allowed: &str) -> Self {
        Self {
            file: String::new(),
            key: key.into(),
            message: message.into(),
            allowed: allowed.into(),
        }
    }

    pub fn in_file(mut self, file: &str) -> Self {
        self.file = file.into();
        self
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // One line, always: messages from the TOML parser may hold newlines.
        let message = self.message.replace('\n', " ");
        write!(
            f,
            "{}: {}: {}; allowed: {}",
            self.file,
            self.key,
            message.trim(),
            self.allowed
        )
    }
}

impl std::error::Error for SceneError {}

/// Read, override and parse a scene file, then validate it.
pub fn load(path: &str, overrides: &[String]) -> Result<validate::Setup, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::new(
            "(file)",
            &format!("cannot read the scene: {e}"),
            "a readable TOML scene file",
        )
        .in_file(path)
    })?;
    parse(&text, overrides)
        .and_then(validate::validate)
        .map_err(|e| e.in_file(path))
}

/// Parse scene text with `key.path=value` overrides applied (no validation).
pub fn parse(text: &str, overrides: &[String]) -> Result<Scene, SceneError> {
    if text.trim().is_empty() {
        return Err(SceneError::new(
            "(scene)",
            "the scene is empty",
            "a TOML scene with dimension, [output], [run] and at least one [[drop]]",
        ));
    }
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| toml_error(text, &e))?;
    if overrides.is_empty() {
        return toml::from_str(text).map_err(|e: toml::de::Error| toml_error(text, &e));
    }
    for assignment in overrides {
        apply_override(&mut table, assignment)?;
    }
    let rewritten = toml::to_string(&table).map_err(|e| SceneError::new("--set", &e.to_string(), "TOML values"))?;
    toml::from_str(&rewritten).map_err(|e: toml::de::Error| {
        let mut err = toml_error(&rewritten, &e);
        err.message.push_str(" (after --set)");
        err
    })
}

/// Turn a TOML/serde error into a SceneError whose key is the dotted path of
/// the offending line (section header + key), found from the error's span.
fn toml_error(text: &str, err: &toml::de::Error) -> SceneError {
    let mut key = String::from("(scene)");
    let mut line_no = 0;
    if let Some(span) = err.span() {
        // The span may start inside a multi-byte character of a damaged file.
        let mut start = span.start.min(text.len());
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        line_no = text[..start].matches('\n').count() + 1;
        let line_start = text[..start].rfind('\n').map(|k| k + 1).unwrap_or(0);
        let full_line = text[line_start..].lines().next().unwrap_or("");
        let header = |l: &str| l.trim().trim_matches(|c| c == '[' || c == ']').trim().to_string();
        let name = full_line.split('=').next().unwrap_or("").trim();
        let candidate = if full_line.trim_start().starts_with('[') {
            // A table header: the table is the key.
            header(full_line)
        } else {
            let section = text[..line_start]
                .lines()
                .rev()
                .map(str::trim)
                .find(|l| l.starts_with('['))
                .map(header);
            match (section, full_line.contains('=')) {
                (Some(s), true) if !s.is_empty() => format!("{s}.{name}"),
                (Some(s), false) => s,
                (_, true) => name.to_string(),
                (None, false) => String::new(),
            }
        };
        if !candidate.is_empty() {
            key = candidate;
        }
    }
    let message = if line_no > 0 {
        format!("line {line_no}: {}", err.message())
    } else {
        err.message().to_string()
    };
    SceneError::new(&key, &message, "the keys and types listed in docs/user-guide.md")
}

/// Apply one `a.b.c=value` override; a numeric segment indexes an array
/// (e.g. `drop.0.velocity=[0,-2]`). The value is TOML, or else a bare string.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), SceneError> {
    let allowed = "key.path=value, e.g. --set time.dt=0.005 or --set drop.0.velocity=[0,-1.5]";
    let (path, raw) = assignment
        .split_once('=')
        .ok_or_else(|| SceneError::new("--set", &format!("'{assignment}' has no '='"), allowed))?;
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("the key v was just written"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let segments: Vec<&str> = path.trim().split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(SceneError::new(
            "--set",
            &format!("'{path}' has an empty segment"),
            allowed,
        ));
    }
    // The run's length is one of run.steps and run.end_time: setting one on
    // the command line replaces the other the file may give.
    if let ["run", length @ ("steps" | "end_time")] = segments.as_slice() {
        let other = if *length == "steps" { "end_time" } else { "steps" };
        if let Some(toml::Value::Table(run)) = table.get_mut("run") {
            run.remove(other);
        }
    }
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = set_path(&mut root, &segments, value, path, allowed);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

fn set_path(
    node: &mut toml::Value,
    segments: &[&str],
    value: toml::Value,
    path: &str,
    allowed: &str,
) -> Result<(), SceneError> {
    let (seg, rest) = (segments[0], &segments[1..]);
    let child = match node {
        toml::Value::Table(t) => {
            if rest.is_empty() {
                t.insert(seg.to_string(), value);
                return Ok(());
            }
            t.entry(seg.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        }
        toml::Value::Array(a) => {
            let index: usize = seg.parse().map_err(|_| {
                SceneError::new("--set", &format!("'{seg}' in '{path}' is not an array index"), allowed)
            })?;
            let len = a.len();
            let slot = a.get_mut(index).ok_or_else(|| {
                SceneError::new(
                    "--set",
                    &format!("index {index} in '{path}' is out of range (length {len})"),
                    allowed,
                )
            })?;
            if rest.is_empty() {
                *slot = value;
                return Ok(());
            }
            slot
        }
        _ => {
            return Err(SceneError::new(
                "--set",
                &format!("'{path}' goes through a value that is not a table"),
                allowed,
            ))
        }
    };
    set_path(child, rest, value, path, allowed)
}

#[cfg(test)]
mod tests {
    use super::parse;

    const SCENE: &str = "dimension = 2\n[output]\ndir = \"out/x\"\n[run]\nsteps = 100\n[[drop]]\nshape = \"disk\"\ndiameter = 10.0\nspacing = 0.8\ncenter = [0.0, 0.0]\n";

    #[test]
    fn setting_the_end_time_replaces_the_step_count() {
        let scene = parse(SCENE, &["run.end_time=2.5".to_string()]).unwrap();
        assert_eq!((scene.run.steps, scene.run.end_time), (None, Some(2.5)));
        let back = parse(SCENE, &["run.end_time=2.5".to_string(), "run.steps=7".to_string()]).unwrap();
        assert_eq!((back.run.steps, back.run.end_time), (Some(7), None));
    }

    #[test]
    fn an_unknown_section_from_set_is_named() {
        // Fuzzing: `--set x.drop=-1` gave an error with an empty key.
        let e = parse(SCENE, &["x.drop=-1".to_string()]).unwrap_err();
        assert_eq!(e.key, "x", "{e}");
        let e = parse(&format!("{SCENE}[nonsense]\na = 1\n"), &[]).unwrap_err();
        assert_eq!(e.key, "nonsense", "{e}");
        let e = parse(&format!("{SCENE}[material]\ntemprature = 1\n"), &[]).unwrap_err();
        assert_eq!(e.key, "material.temprature", "{e}");
    }
}
