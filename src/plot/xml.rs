//! The one XML escape: text for element content and attribute values, used
//! by every writer of SVG or XML text that holds user input (the plotter
//! escapes every label it is given through it).

/// `s` with `&`, `<`, `>` and `"` escaped.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_four_characters_are_escaped() {
        assert_eq!(super::escape("a<b&\"c\">"), "a&lt;b&amp;&quot;c&quot;&gt;");
    }
}
