//! Numbers written as text, as file formats hold them.

/// The numbers of a DICOM multi-valued decimal string (`ContourData`'s raw bytes): values
/// separated by backslashes, each optionally padded with ASCII whitespace. Each value is the
/// correctly rounded float64 of its text (as Python's `float` gives). None when a value is not
/// a number or the text holds a byte other than ASCII: the caller falls back to a slower path
/// that names the problem.
///
/// ```
/// use toposlice_core::text::decimal_strings;
/// assert_eq!(decimal_strings(b"17.72\\-336.73 \\ 1e2"), Some(vec![17.72, -336.73, 100.0]));
/// assert_eq!(decimal_strings(b"  "), Some(vec![]));
/// assert_eq!(decimal_strings(b"1\\x"), None);
/// ```
pub fn decimal_strings(raw: &[u8]) -> Option<Vec<f64>> {
    if !raw.iter().all(|&c| c.is_ascii() && !(0x1c..=0x1f).contains(&c)) {
        return None; // (separators that Python's str.split knows and Rust's does not)
    }
    let text = std::str::from_utf8(raw).ok()?;
    let mut out = Vec::with_capacity(raw.len() / 6 + 1);
    for token in text.split(|c: char| c == '\\' || c.is_ascii_whitespace() || c == '\x0b') {
        if !token.is_empty() {
            out.push(token.parse::<f64>().ok()?);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_forms_and_failures() {
        assert_eq!(decimal_strings(b"+1.5E-1\\.5\\5.\\-0"), Some(vec![0.15, 0.5, 5.0, -0.0]));
        assert_eq!(decimal_strings(b"1\t2\n3\r4\x0b5\x0c6"), Some(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        assert_eq!(decimal_strings(b"\\\\"), Some(vec![]));
        assert_eq!(decimal_strings(b"1e"), None);
        assert_eq!(decimal_strings(b"1_0"), None);
        assert_eq!(decimal_strings("1\u{e9}".as_bytes()), None);
        assert_eq!(decimal_strings(b"1\x1c2"), None);
        // correctly rounded, as Python's float
        assert_eq!(decimal_strings(b"0.1\\2.2250738585072014e-308"), Some(vec![0.1, 2.2250738585072014e-308]));
    }
}
