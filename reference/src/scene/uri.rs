//! Buffer and image URIs: `data:` (base64 or percent-encoded) or a path relative to the scene's folder that stays
//! inside it, read bounded.
use super::short;
use std::path::Path;

/// `scheme:` at the start of a URI (RFC 3986: a letter, then letters, digits, `+`, `-`, `.`).
fn has_scheme(uri: &str) -> bool {
    match uri.find(':') {
        Some(i) if i > 0 => {
            let s = &uri[..i];
            s.starts_with(|c: char| c.is_ascii_alphabetic())
                && s.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        }
        _ => false,
    }
}

/// A buffer or image URI: a base64 data URI, or a relative path that stays inside the scene's folder (no
/// absolute paths, no `..` above it, no scheme such as `file:`, no symlink out of it), naming a regular file of at
/// most `max` bytes. Messages name the URI, never the file's contents.
/// A URI's bytes: at most `max` (an error past it), or with `prefix` the first `max` bytes of the file.
pub(super) fn read_uri(uri: &str, base: Option<&Path>, max: u64, prefix: bool) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let comma = rest.find(',').ok_or("malformed data URI")?;
        let (meta, data) = (&rest[..comma], &rest[comma + 1..]);
        if !meta.ends_with(";base64") {
            return Err("only base64 data URIs are supported".into());
        }
        // (a buffer's data URI is already in memory, in the document: its byteLength needs no cap here)
        if !prefix && data.len() as u64 / 4 * 3 > max {
            return Err(format!("data URI is over the limit of {max} bytes"));
        }
        return base64_decode(data).ok_or_else(|| "invalid base64 in data URI".into());
    }
    let shown = uri_label(uri);
    if has_scheme(uri) {
        return Err(format!("URI {shown:?}: only data: URIs and paths relative to the scene's folder are allowed"));
    }
    let base = base.ok_or("external URI in a scene that has no directory")?;
    let decoded = percent_decode(uri);
    let rel = Path::new(&decoded);
    let mut depth = 0i64;
    for c in rel.components() {
        match c {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("URI {shown:?} leaves the scene's folder (..)"));
                }
            }
            std::path::Component::RootDir | std::path::Component::Prefix(_) => {
                return Err(format!("URI {shown:?} is an absolute path; URIs must be relative to the scene's folder"));
            }
        }
    }
    let p = base.join(rel);
    let root = std::fs::canonicalize(base).map_err(|e| format!("scene folder {}: {e}", base.display()))?;
    let real = std::fs::canonicalize(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    if !real.starts_with(&root) {
        return Err(format!("URI {shown:?} resolves outside the scene's folder (through a symlink)"));
    }
    let r = if prefix { crate::files::read_regular_prefix(&real, max) } else { crate::files::read_regular(&real, max) };
    r.map_err(|e| format!("{}: {e}", crate::files::printable(&p.display().to_string())))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        // (on bytes: the two characters after '%' may be the start of a multi-byte character)
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = |c: u8| (c as char).to_digit(16);
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace() && *c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= val(c)? << (18 - 6 * i);
        }
        let n = chunk.len();
        if n < 2 {
            return None;
        }
        out.push((acc >> 16) as u8);
        if n > 2 {
            out.push((acc >> 8) as u8);
        }
        if n > 3 {
            out.push(acc as u8);
        }
    }
    Some(out)
}

pub(super) fn uri_label(uri: &str) -> String {
    if uri.starts_with("data:") {
        "<data URI>".into()
    } else {
        short(uri, 120)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_decode_on_bytes() {
        assert_eq!(percent_decode("a%20b"), "a b");
        // the second digit is the first byte of a two-byte character: no escape, and no panic
        assert_eq!(percent_decode("x%aé.bin"), "x%aé.bin");
        assert_eq!(percent_decode("%e2%82%ac"), "€");
        assert_eq!(percent_decode("100%"), "100%");
    }
}
