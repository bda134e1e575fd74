//! The optional shared token of `HelloToken`, for links that leave loopback through a
//! tunnel: read once at start-up from a file or an environment variable, compared in
//! constant time.

use awda_schema::limits::MAX_TOKEN_LEN;
use std::path::Path;

/// The environment variable holding the token when no `--token-file` is given.
pub const TOKEN_ENV: &str = "AWDA_TOKEN";

/// The token to require: from `file` (surrounding whitespace trimmed) if given, else
/// from `env` (the value of [`TOKEN_ENV`]); `None` when neither is set.
pub fn load(file: Option<&Path>, env: Option<String>) -> Result<Option<String>, String> {
    let (text, from) = match (file, env) {
        (Some(f), _) => (
            std::fs::read_to_string(f).map_err(|e| format!("token file {}: {e}", f.display()))?,
            format!("token file {}", f.display()),
        ),
        (None, Some(v)) => (v, TOKEN_ENV.to_string()),
        (None, None) => return Ok(None),
    };
    let token = text.trim();
    if token.is_empty() {
        return Err(format!("{from}: the token is empty"));
    }
    if token.len() > MAX_TOKEN_LEN {
        return Err(format!(
            "{from}: the token is {} bytes, at most {MAX_TOKEN_LEN}",
            token.len()
        ));
    }
    Ok(Some(token.to_string()))
}

/// True when the two tokens are equal; the time taken does not depend on where they
/// first differ.
pub fn same(given: &str, want: &str) -> bool {
    let (a, b) = (given.as_bytes(), want.as_bytes());
    let mut diff = a.len() ^ b.len();
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= usize::from(x ^ y);
    }
    diff == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compares_whole_tokens() {
        assert!(same("s3cret", "s3cret"));
        assert!(!same("s3cret", "s3creT"));
        assert!(!same("s3cret", "s3cret2"));
        assert!(!same("", "x"));
    }

    #[test]
    fn loads_from_file_or_env() {
        let dir = std::env::temp_dir().join(format!("awda-token-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("token");
        std::fs::write(&f, "  abc\n").unwrap();
        assert_eq!(
            load(Some(&f), Some("env".into())).unwrap().as_deref(),
            Some("abc")
        );
        assert_eq!(
            load(None, Some("env".into())).unwrap().as_deref(),
            Some("env")
        );
        assert_eq!(load(None, None).unwrap(), None);
        std::fs::write(&f, "\n").unwrap();
        assert!(load(Some(&f), None).unwrap_err().contains("empty"));
        std::fs::write(&f, "x".repeat(MAX_TOKEN_LEN + 1)).unwrap();
        assert!(load(Some(&f), None).unwrap_err().contains("at most"));
        assert!(load(Some(&dir.join("missing")), None).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
