//! The AUVMS stack's config, model and scenario files: reading TOML into
//! `deny_unknown_fields` serde types, with errors that name the file, the key and what is
//! allowed, and the range checks every file's validation uses.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// Why a config, model or scenario file was refused. The `Display` form is one line that names
/// the file, the key and the allowed values, fit to print as the binary's only error line.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}{message}", file_prefix(.path))]
    Parse { path: PathBuf, message: String },
    #[error("{}key `{key}` = {value}: {allowed}", file_prefix(.path))]
    Invalid {
        path: PathBuf,
        key: String,
        value: String,
        allowed: String,
    },
}

/// `"{path}: "`, or nothing for an error not yet attributed to a file.
fn file_prefix(path: &Path) -> String {
    if path.as_os_str().is_empty() {
        String::new()
    } else {
        format!("{}: ", path.display())
    }
}

impl ConfigError {
    /// An out-of-range or otherwise invalid value; `path` is filled in by [`load_toml`].
    pub fn invalid(
        key: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            path: PathBuf::new(),
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// The same error, attributed to `path` unless it already names its file (an error in a
    /// file that `path` refers to, such as a scenario a config names, keeps that file).
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            Self::Invalid {
                path: own,
                key,
                value,
                allowed,
            } if own.as_os_str().is_empty() => Self::Invalid {
                path: path.to_owned(),
                key,
                value,
                allowed,
            },
            Self::Parse { path: own, message } if own.as_os_str().is_empty() => Self::Parse {
                path: path.to_owned(),
                message,
            },
            other => other,
        }
    }
}

/// Parses `text` (the contents of `path`, or an embedded default named by `path`) into `T`.
/// toml's own message names the key and the line; it is folded into one line.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: path.to_owned(),
        message: one_line(text, &e),
    })
}

/// A digest that two processes compare to tell whether they read the same file: FNV-1a (64
/// bit) of the value's TOML form, so a built-in name and a file of the same content agree and
/// comments, key order and number spelling do not count. Never 0 (0 means "none" on the
/// wire). Not a security hash: it catches mistakes, not forgeries.
pub fn digest<T: serde::Serialize>(value: &T, path: &Path) -> Result<u64, ConfigError> {
    use std::hash::Hasher;
    let text = toml::to_string(value).map_err(|e| ConfigError::Parse {
        path: path.to_owned(),
        message: format!("cannot be written as TOML for its digest: {e}"),
    })?;
    let mut hasher = fnv::FnvHasher::default();
    hasher.write(text.as_bytes());
    Ok(hasher.finish().max(1))
}

/// Reads and parses the TOML file at `path`.
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_toml(&text, path)
}

/// toml's errors span several lines (a caret drawing under the offending line); keep the
/// location and the message.
fn one_line(text: &str, error: &toml::de::Error) -> String {
    let message = error.message().trim().replace('\n', " ");
    match error.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            match key_at(text, span.start) {
                Some(key) => format!("line {line}, column {column}: key `{key}`: {message}"),
                None => format!("line {line}, column {column}: {message}"),
            }
        }
        None => message,
    }
}

/// The dotted key whose `key = value` line holds byte `offset` (inside the nearest `[table]`
/// above it), or the table whose `[table]` or `[[table]]` header line does (an array of
/// tables given the wrong number of times, a table missing a key), for errors toml reports by
/// position only (wrong type, bad value, wrong length, syntax).
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[line_start..line_end].trim();
    if let Some(header) = line.strip_prefix('[') {
        let name = header.trim_start_matches('[').split(']').next()?.trim();
        return (!name.is_empty()).then(|| name.to_owned());
    }
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && !l.starts_with("[["))
        .and_then(|l| l.strip_prefix('[')?.split(']').next())
        .map(str::trim);
    Some(match table {
        Some(table) if !table.is_empty() => format!("{table}.{key}"),
        _ => key.to_owned(),
    })
}

/// Checks that `value` is finite and within `[min, max]`.
pub fn check_range(key: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("allowed: a finite number in [{min}, {max}]"),
        ))
    }
}

/// Checks that `value` is finite and within `(0, max]`.
pub fn check_positive(key: &str, value: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("allowed: a finite number in (0, {max}]"),
        ))
    }
}

/// Checks that an integer `value` is within `[min, max]`.
pub fn check_count(key: &str, value: usize, min: usize, max: usize) -> Result<(), ConfigError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            value,
            format!("allowed: an integer in [{min}, {max}]"),
        ))
    }
}

/// A config file type: TOML into a `deny_unknown_fields` serde type, then [`ConfigFile::validate`]
/// of every value, with errors that name the file and the key.
pub trait ConfigFile: serde::de::DeserializeOwned + serde::Serialize + Sized {
    /// Checks every value against its allowed range; the error names the key and the range.
    fn validate(&self) -> Result<(), ConfigError>;

    /// Parses and validates `text`; errors name `path` (a file or a label).
    fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let config: Self = parse_toml(text, path)?;
        config.validate().map_err(|e| e.in_file(path))?;
        Ok(config)
    }

    /// Reads and validates the file at `path`.
    fn load(path: &Path) -> Result<Self, ConfigError> {
        let config: Self = load_toml(path)?;
        config.validate().map_err(|e| e.in_file(path))?;
        Ok(config)
    }

    /// The effective config as TOML (what `--print-config` prints).
    fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot print config: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Rt {
        fifo_priority: u8,
    }

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct File {
        rate_hz: f64,
        rt: Rt,
    }

    fn error_of(text: &str) -> String {
        parse_toml::<File>(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_wrong_type_inside_a_table_names_the_dotted_key() {
        let error = error_of("rate_hz = 1.0\n[rt]\nfifo_priority = \"high\"\n");
        assert!(error.contains("key `rt.fifo_priority`"), "{error}");
    }

    #[test]
    fn an_array_of_tables_of_the_wrong_length_names_its_key() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Point {
            x: f64,
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Points {
            point: [Point; 3],
        }
        let text = "[[point]]\nx = 1.0\n\n[[point]]\nx = 2.0\n";
        let error = parse_toml::<Points>(text, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("line 1") && error.contains("key `point`") && error.contains("length 3"),
            "{error}"
        );
    }

    #[test]
    fn a_syntax_error_names_the_key_of_its_line() {
        let error = error_of("rate_hz = \n");
        assert!(
            error.contains("c.toml") && error.contains("key `rate_hz`"),
            "{error}"
        );
    }
}
