//! What is wrong with a scenario, and where in its text: [`Invalid`] is what
//! a check finds (a key path and a message), [`ScenarioError`] the same once
//! its key is found in the source, which is what `quadmpc check` prints.

use super::limits::MAX_SCENARIO_BYTES;

/// A scenario error, with the key it is about and where it is in the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{key}: {message}", location(*.line, *.column))]
pub struct ScenarioError {
    /// Dotted path of the offending key, e.g. `vehicle.mass_kg`.
    pub key: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

/// Something a scenario asks for that it may not get: a path the vehicle
/// cannot follow, or one that leaves the flight envelope. Not an error; the
/// flights fly, and the warning goes into the run's report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{key}: {message}", location(*.line, *.column))]
pub struct ScenarioWarning {
    pub key: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("line {l}, column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    }
}

/// What a check found, before it is located in the source. A section checks
/// itself with keys relative to the section (`step_s`), and whoever composes
/// the sections puts the section's path in front ([`Invalid::within`]), so a
/// section does not need to know where it sits. A finding about a setting of
/// another section (an experiment too long for `reference.duration_s`)
/// carries that setting's full path instead ([`Invalid::at`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted key path; empty for the section itself.
    pub key: String,
    pub message: String,
    /// The key is a full path: [`Invalid::within`] leaves it as it is.
    full: bool,
}

impl Invalid {
    /// A finding about `key`, relative to the section being checked.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
            full: false,
        }
    }

    /// A finding about the setting at the full path `key`.
    pub fn at(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            full: true,
            ..Self::new(key, message)
        }
    }

    /// The same finding seen from the section that contains `section`.
    pub fn within(self, section: &str) -> Self {
        if self.full {
            return self;
        }
        let key = match self.key.as_str() {
            "" => section.to_string(),
            k => format!("{section}.{k}"),
        };
        Self { key, ..self }
    }

    /// The finding located in the scenario's text `src`.
    pub fn located(self, src: &str) -> ScenarioError {
        let (line, column) = locate(src, &self.key);
        ScenarioError {
            key: self.key,
            line,
            column,
            message: self.message,
        }
    }

    /// The finding as a warning, located in the scenario's text `src`.
    pub fn warning(self, src: &str) -> ScenarioWarning {
        let ScenarioError {
            key,
            line,
            column,
            message,
        } = self.located(src);
        ScenarioWarning {
            key,
            line,
            column,
            message,
        }
    }
}

/// `Err(Invalid::new(key, message))`, for checks that return at once.
pub(super) fn invalid<T>(key: &str, message: impl Into<String>) -> Result<T, Invalid> {
    Err(Invalid::new(key, message))
}

/// The error for a scenario over [`MAX_SCENARIO_BYTES`]: `len` bytes, or
/// `None` for a stream of unknown length.
pub fn too_large(len: Option<u64>) -> ScenarioError {
    let size = len.map_or("more than that".into(), |n| bytes(n as f64));
    ScenarioError {
        key: "(file)".into(),
        line: None,
        column: None,
        message: format!(
            "a scenario is at most {} MiB, this is {size}: is it a scenario?",
            MAX_SCENARIO_BYTES >> 20
        ),
    }
}

/// A name as it can be printed: escaped, and cut short if long.
pub(super) fn shown(name: &str) -> String {
    let escaped: String = name.escape_debug().collect();
    match escaped.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &escaped[..i]),
        None => escaped,
    }
}

/// A byte count for a message: "440 MB".
pub(super) fn bytes(n: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = n;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < units.len() {
        v /= 1000.0;
        unit += 1;
    }
    format!("{} {}", short(v), units[unit])
}

/// A number for a message: at most three decimals, or in exponent form when
/// very large or small (`1e300`, not three hundred digits).
pub(super) fn short(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
}

/// The error for text that is not TOML or does not fit the schema: toml
/// gives the offset, the key is read off the text there.
pub(super) fn from_toml_error(src: &str, e: &toml::de::Error) -> ScenarioError {
    let (line, column) = match e.span() {
        Some(span) => {
            let (l, c) = line_col(src, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    // toml's message repeats the source excerpt; keep its first line.
    let message = e
        .message()
        .lines()
        .next()
        .unwrap_or("invalid TOML")
        .to_string();
    let mut key = key_at(src, e.span().map(|s| s.start));
    // A missing field is reported on its table: name the field too.
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'))
    {
        key = if key == "(file)" {
            field.to_string()
        } else {
            format!("{key}.{field}")
        };
    }
    ScenarioError {
        key,
        line,
        column,
        message,
    }
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, column)
}

/// Best-effort dotted key at a byte offset: the enclosing table header plus the
/// key on that line.
fn key_at(src: &str, offset: Option<usize>) -> String {
    let Some(offset) = offset else {
        return String::from("(file)");
    };
    let before = &src[..offset.min(src.len())];
    let mut table = String::new();
    for line in before.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
    }
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = src[line_start..]
        .find('\n')
        .map_or(src.len(), |i| line_start + i);
    let this_line = src[line_start..line_end].trim();
    let key = if this_line.starts_with('[') {
        // The error is on a table header (e.g. a field missing from it).
        table = this_line
            .trim_matches(|c| c == '[' || c == ']')
            .trim()
            .to_string();
        String::new()
    } else {
        this_line.split('=').next().unwrap_or("").trim().to_string()
    };
    match (table.is_empty(), key.is_empty()) {
        (true, true) => "(file)".into(),
        (true, false) => key,
        (false, true) => table,
        (false, false) => format!("{table}.{key}"),
    }
}

/// Line and column of a dotted key (`a.b[2].c`) in the source, for errors
/// found after parsing. Falls back to the nearest existing parent.
pub fn locate(src: &str, key: &str) -> (Option<usize>, Option<usize>) {
    let Ok(doc) = src.parse::<toml_edit::Document<String>>() else {
        return (None, None);
    };
    let mut item: &toml_edit::Item = doc.as_item();
    let mut best = None;
    for part in key.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..part.len() - 1].parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        let Some(next) = item.get(name) else { break };
        item = next;
        if let Some(i) = index {
            let Some(next) = item.get(i) else { break };
            item = next;
        }
        if let Some(span) = item_span(item) {
            best = Some(span);
        }
    }
    match best {
        Some(offset) => {
            let (l, c) = line_col(src, offset);
            (Some(l), Some(c))
        }
        None => (None, None),
    }
}

fn item_span(item: &toml_edit::Item) -> Option<usize> {
    match item {
        toml_edit::Item::Value(v) => v.span().map(|s| s.start),
        toml_edit::Item::Table(t) => t.span().map(|s| s.start),
        toml_edit::Item::ArrayOfTables(a) => a.span().map(|s| s.start),
        toml_edit::Item::None => None,
    }
}
