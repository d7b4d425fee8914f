//! Values from report.json as page text: escaped for HTML (`esc`, `jtext`), as relative links (`href`), and the
//! numbers and ladders as a person writes them. The file may come from anyone.
use serde_json::Value;
use std::fmt::Write as _;

/// The audit's methods in the viewer's order (after the reference), with their labels.
pub const METHODS: [(&str, &str); 4] = [("pt", "PT"), ("pt+oidn", "PT + OIDN"), ("ic", "IC"), ("ic+oidn", "IC + OIDN")];

pub(super) fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A relative file name as an attribute value (path segments percent-encoded where not plain).
pub(super) fn href(rel: &str) -> String {
    let mut o = String::new();
    for b in rel.bytes() {
        if b.is_ascii_alphanumeric() || b"-_./+".contains(&b) {
            o.push(b as char);
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

/// A value from report.json as page text, escaped (a number as written, a string as its text, "?" if absent):
/// the file may come from anyone.
pub(super) fn jtext(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "?".into(),
        Some(Value::String(s)) => esc(s),
        Some(x) => esc(&x.to_string()),
    }
}

pub(super) fn num(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

pub(super) fn fmt(x: Option<f64>, d: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.d$}"),
        _ => "—".into(),
    }
}

/// A number as a person writes it: at most 4 decimals, no trailing zeros (an f32 0.4 read back as 0.4000000059…
/// is 0.4).
fn short(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    s.to_string()
}

/// The audit's ladders: `[4, 16]` → `4, 16`; `[[0.4, 4], [0.2, 16]]` → `0.4:4, 0.2:16`.
pub(super) fn ladder(v: Option<&Value>) -> String {
    let Some(a) = v.and_then(Value::as_array) else { return "?".into() };
    let one = |x: &Value| match x {
        Value::Array(p) => {
            p.iter().map(|y| y.as_f64().map_or_else(|| y.to_string(), short)).collect::<Vec<_>>().join(":")
        }
        _ => x.as_f64().map_or_else(|| x.to_string(), short),
    };
    a.iter().map(one).collect::<Vec<_>>().join(", ")
}

pub(super) fn text<'a>(v: &'a Value, k: &str) -> &'a str {
    v.get(k).and_then(Value::as_str).unwrap_or("")
}

pub(super) fn method_label(m: &str) -> &str {
    METHODS.iter().find(|(k, _)| *k == m).map_or(m, |(_, l)| l)
}
