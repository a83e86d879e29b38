//! A server-sent events parser (the WHATWG event-stream format): bytes in,
//! whole events out. An event is dispatched only at the blank line that ends
//! it, so a connection cut in the middle of one yields nothing of it, and the
//! last id dispatched is the one to resume after.

/// One event as the stream carried it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RawEvent {
    /// The `id` field in force (the last one the stream set).
    pub id: Option<String>,
    /// The `event` field, `message` when absent.
    pub event: String,
    /// The `data` lines joined with `\n`.
    pub data: String,
}

#[derive(Debug, Default)]
pub(crate) struct Parser {
    /// Bytes of a line not yet ended.
    line: Vec<u8>,
    /// The last chunk ended with `\r`: a `\n` opening the next one belongs to it.
    after_cr: bool,
    /// The id field in force, and the id of the last event dispatched.
    id: Option<String>,
    dispatched: Option<String>,
    event: String,
    data: String,
    has_data: bool,
}

impl Parser {
    /// Feed bytes; complete events are appended to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<RawEvent>) {
        let mut rest = bytes;
        if self.after_cr {
            self.after_cr = false;
            if let [b'\n', tail @ ..] = rest {
                rest = tail;
            }
        }
        while let Some(pos) = rest.iter().position(|&b| b == b'\n' || b == b'\r') {
            self.line.extend_from_slice(&rest[..pos]);
            let line = std::mem::take(&mut self.line);
            self.field(&String::from_utf8_lossy(&line), out);
            let cr = rest[pos] == b'\r';
            rest = &rest[pos + 1..];
            if cr {
                match rest {
                    [b'\n', tail @ ..] => rest = tail,
                    [] => self.after_cr = true,
                    _ => {}
                }
            }
        }
        self.line.extend_from_slice(rest);
    }

    /// A new connection: what was not dispatched is dropped, an id field of
    /// it too; the last id dispatched stays (the reconnection sent it).
    pub fn reset(&mut self) {
        self.id = self.dispatched.clone();
        self.line.clear();
        self.after_cr = false;
        self.event.clear();
        self.data.clear();
        self.has_data = false;
    }

    fn field(&mut self, line: &str, out: &mut Vec<RawEvent>) {
        if line.is_empty() {
            if self.has_data {
                let mut data = std::mem::take(&mut self.data);
                if data.ends_with('\n') {
                    data.pop();
                }
                let event = std::mem::take(&mut self.event);
                self.dispatched = self.id.clone();
                out.push(RawEvent {
                    id: self.id.clone(),
                    event: if event.is_empty() {
                        "message".into()
                    } else {
                        event
                    },
                    data,
                });
            }
            self.event.clear();
            self.data.clear();
            self.has_data = false;
            return;
        }
        if line.starts_with(':') {
            return; // a comment: keep-alive
        }
        let (name, value) = match line.split_once(':') {
            Some((n, v)) => (n, v.strip_prefix(' ').unwrap_or(v)),
            None => (line, ""),
        };
        match name {
            "event" => self.event = value.to_string(),
            "data" => {
                self.data.push_str(value);
                self.data.push('\n');
                self.has_data = true;
            }
            "id" if !value.contains('\0') => self.id = Some(value.to_string()),
            _ => {} // `retry` and unknown fields
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(chunks: &[&[u8]]) -> Vec<RawEvent> {
        let mut p = Parser::default();
        let mut out = Vec::new();
        for c in chunks {
            p.push(c, &mut out);
        }
        out
    }

    fn ev(id: &str, event: &str, data: &str) -> RawEvent {
        RawEvent {
            id: Some(id.into()),
            event: event.into(),
            data: data.into(),
        }
    }

    #[test]
    fn events_split_anywhere_come_out_whole() {
        let text = b"id: 1\nevent: status\ndata: {\"status\":\"queued\"}\n\n: keep-alive\n\nid: 2\nevent: progress\ndata: {\"a\":1}\n\n";
        let whole = parse(&[text]);
        assert_eq!(
            whole,
            vec![
                ev("1", "status", "{\"status\":\"queued\"}"),
                ev("2", "progress", "{\"a\":1}")
            ]
        );
        for cut in 0..text.len() {
            assert_eq!(parse(&[&text[..cut], &text[cut..]]), whole, "cut at {cut}");
        }
        let bytes: Vec<&[u8]> = text.chunks(1).collect();
        assert_eq!(parse(&bytes), whole);
    }

    #[test]
    fn line_endings_multiline_data_and_unfinished_events() {
        let out = parse(&[
            b"id:7\r\nevent:x\r\ndata:a\r\ndata: b\r",
            b"\n\r\nid: 8\ndata: c\n",
        ]);
        assert_eq!(out, vec![ev("7", "x", "a\nb")]);
        // the unfinished event 8 is not dispatched; a lone \r ends lines too
        let out = parse(&[b"data: z\r\r"]);
        assert_eq!(
            out,
            vec![RawEvent {
                id: None,
                event: "message".into(),
                data: "z".into()
            }]
        );
    }

    #[test]
    fn a_reset_drops_the_partial_event_and_keeps_the_dispatched_id() {
        let mut p = Parser::default();
        let mut out = Vec::new();
        p.push(b"id: 3\nevent: a\ndata: 1\n\nid: 4\nevent: b\nda", &mut out);
        p.reset();
        p.push(b"event: c\ndata: 2\n\n", &mut out);
        assert_eq!(out, vec![ev("3", "a", "1"), ev("3", "c", "2")]);
    }
}
