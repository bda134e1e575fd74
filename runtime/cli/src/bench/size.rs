//! The binary's size, as built and stripped.

use serde_json::{json, Value};

/// Bytes of this executable and of a stripped copy.
pub(super) fn binary_size() -> Value {
    let Ok(exe) = std::env::current_exe() else {
        return Value::Null;
    };
    let size = std::fs::metadata(&exe).map(|m| m.len()).unwrap_or(0);
    let stripped_path =
        std::env::temp_dir().join(format!("awda-run-stripped-{}", std::process::id()));
    let stripped = std::process::Command::new("strip")
        .arg("-o")
        .arg(&stripped_path)
        .arg(&exe)
        .status()
        .ok()
        .filter(|s| s.success())
        .and_then(|_| std::fs::metadata(&stripped_path).ok())
        .map(|m| m.len());
    let _ = std::fs::remove_file(&stripped_path);
    json!({"bytes": size, "stripped_bytes": stripped})
}
