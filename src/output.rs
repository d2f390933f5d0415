//! Where a command's output goes: a file or standard output.

use std::io::Write;
use std::path::Path;

use crate::error::CliError;

/// Writes `text` to `path`, or to standard output when `path` is `None`.
///
/// A closed pipe on standard output (`strata model info ... | head`) is not
/// an error: the reader has what it wanted.
pub fn emit(text: &str, path: Option<&Path>) -> Result<(), CliError> {
    match path {
        Some(p) => std::fs::write(p, text).map_err(|e| CliError::WriteOutput {
            target: p.display().to_string(),
            message: e.to_string(),
        }),
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                Err(e) => Err(CliError::WriteOutput {
                    target: "standard output".into(),
                    message: e.to_string(),
                }),
            }
        }
    }
}

/// `value` as compact JSON followed by a newline.
pub fn to_json_line(value: &impl serde::Serialize) -> String {
    // Serializing plain structs of numbers and strings cannot fail.
    let mut s = serde_json::to_string(value).expect("output types serialize");
    s.push('\n');
    s
}
