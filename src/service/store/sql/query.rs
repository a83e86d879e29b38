//! Statements with their arguments, written once with `?` for each argument
//! and numbered for the dialect that wants `$1`, `$2`, ...: the list filters,
//! their page cursor, and the statements both stores run as they are.

use crate::service::store::ListFilter;

use super::row::{COLUMNS, EVENT_COLUMNS, LIST_COLUMNS};

/// How a dialect marks an argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placeholders {
    /// `?` (SQLite): arguments in the order they appear.
    Question,
    /// `$1`, `$2`, ... (PostgreSQL).
    Dollar,
}

impl Placeholders {
    /// `sql` with its `?` marks in this style, numbered from `first` (the
    /// statement's texts hold no `?` but argument marks).
    pub fn mark(self, sql: &str, first: usize) -> String {
        match self {
            Placeholders::Question => sql.to_string(),
            Placeholders::Dollar => {
                let mut out = String::with_capacity(sql.len() + 8);
                let mut n = first;
                for c in sql.chars() {
                    if c == '?' {
                        out.push_str(&format!("${n}"));
                        n += 1;
                    } else {
                        out.push(c);
                    }
                }
                out
            }
        }
    }
}

/// An argument of a built statement.
#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    Text(String),
    Int(i64),
}

/// A statement being built, and its arguments in order.
#[derive(Debug, Clone)]
pub struct Query {
    pub sql: String,
    pub args: Vec<Arg>,
    style: Placeholders,
}

impl Query {
    pub fn new(style: Placeholders, sql: &str) -> Query {
        Query {
            sql: style.mark(sql, 1),
            args: Vec::new(),
            style,
        }
    }

    /// Append `sql`, whose `?` marks take `args` in order.
    pub fn push(&mut self, sql: &str, args: impl IntoIterator<Item = Arg>) {
        self.sql
            .push_str(&self.style.mark(sql, self.args.len() + 1));
        self.args.extend(args);
        debug_assert_eq!(
            self.args.len(),
            match self.style {
                Placeholders::Question => self.sql.matches('?').count(),
                Placeholders::Dollar => self.sql.matches('$').count(),
            }
        );
    }
}

/// A filter's WHERE clause (without the page cursor) after `sql`.
fn filtered(style: Placeholders, sql: &str, f: &ListFilter) -> Query {
    let mut q = Query::new(style, sql);
    q.push(" WHERE 1 = 1", []);
    if !f.statuses.is_empty() {
        let marks = vec!["?"; f.statuses.len()].join(", ");
        q.push(
            &format!(" AND status IN ({marks})"),
            f.statuses.iter().map(|s| Arg::Text(s.as_str().into())),
        );
    }
    if let Some(p) = &f.name_prefix {
        q.push(
            " AND substr(name, 1, length(CAST(? AS TEXT))) = ?",
            [Arg::Text(p.clone()), Arg::Text(p.clone())],
        );
    }
    if let Some(t) = f.created_after {
        q.push(" AND created_at >= ?", [Arg::Int(t)]);
    }
    if let Some(t) = f.created_before {
        q.push(" AND created_at < ?", [Arg::Int(t)]);
    }
    q
}

/// How many jobs the filter selects.
pub fn count(style: Placeholders, f: &ListFilter) -> Query {
    filtered(style, "SELECT COUNT(*) FROM jobs", f)
}

/// Where the page after job `after` starts: (created_at, id) of that job.
pub const CURSOR: &str = "SELECT created_at, id FROM jobs WHERE id = ?";

/// One page of the filtered jobs, newest first, after `cursor` (the
/// previous page's last job, read with [`CURSOR`]).
pub fn page(style: Placeholders, f: &ListFilter, cursor: Option<(i64, String)>) -> Query {
    let mut q = filtered(style, &format!("SELECT {LIST_COLUMNS} FROM jobs"), f);
    if let Some((t, id)) = cursor {
        q.push(
            " AND (created_at < ? OR (created_at = ? AND id < ?))",
            [Arg::Int(t), Arg::Int(t), Arg::Text(id)],
        );
    }
    q.push(
        " ORDER BY created_at DESC, id DESC LIMIT ?",
        [Arg::Int(f.limit as i64)],
    );
    q
}

/// A job by id.
pub fn get_job() -> String {
    format!("SELECT {COLUMNS} FROM jobs WHERE id = ?")
}

/// The job stored with an idempotency key.
pub fn job_by_key() -> String {
    format!("SELECT {COLUMNS} FROM jobs WHERE idempotency_key = ?")
}

/// At most a number of a job's events after a seq, in order.
pub fn events_after() -> String {
    format!("SELECT {EVENT_COLUMNS} FROM events WHERE job_id = ? AND seq > ? ORDER BY seq LIMIT ?")
}

/// A new job: id, name, status, created_at, spec, idempotency_key, plan,
/// needs.
pub const INSERT_JOB: &str = "INSERT INTO jobs (id, name, status, created_at, spec, idempotency_key, plan, needs) VALUES (?, ?, ?, ?, ?, ?, ?, ?)";
/// A sweep's head: id, name, created_at, spec, idempotency_key.
pub const INSERT_SWEEP: &str =
    "INSERT INTO sweeps (id, name, created_at, spec, idempotency_key) VALUES (?, ?, ?, ?, ?)";
/// One child of a sweep: sweep_id, idx, job_id, params.
pub const INSERT_SWEEP_JOB: &str =
    "INSERT INTO sweep_jobs (sweep_id, idx, job_id, params) VALUES (?, ?, ?, ?)";
/// The sweep stored with an idempotency key.
pub const SWEEP_BY_KEY: &str = "SELECT id FROM sweeps WHERE idempotency_key = ?";
/// A sweep's head: name, created_at, spec, idempotency_key.
pub const GET_SWEEP: &str =
    "SELECT name, created_at, spec, idempotency_key FROM sweeps WHERE id = ?";
/// A sweep's children in order: job_id, params.
pub const SWEEP_CHILDREN: &str =
    "SELECT job_id, params FROM sweep_jobs WHERE sweep_id = ? ORDER BY idx";
/// A sweep's record, children first.
pub const DELETE_SWEEP: [&str; 2] = [
    "DELETE FROM sweep_jobs WHERE sweep_id = ?",
    "DELETE FROM sweeps WHERE id = ?",
];
/// A new input: id, size, summary, created_at, used_at; nothing when its
/// id is stored.
pub const INSERT_INPUT: &str = "INSERT INTO inputs (id, size, summary, created_at, used_at) VALUES (?, ?, ?, ?, ?) ON CONFLICT (id) DO NOTHING";
/// An input uploaded again: used_at, id.
pub const TOUCH_INPUT: &str = "UPDATE inputs SET used_at = ? WHERE id = ?";
/// An input by id: id, size, summary, created_at, used_at.
pub const GET_INPUT: &str =
    "SELECT id, size, summary, created_at, used_at FROM inputs WHERE id = ?";
/// The queued and running jobs whose spec names an input: the pattern
/// `%<input id>%` ([`input_pattern`]), at most a number, oldest first. An id
/// is `sha256:` and hex digits, so it holds no LIKE wildcard, and it names
/// one content only: a spec that holds it refers to that input (a job that
/// merely mentions it, in its name say, keeps it too, which is safe).
pub const INPUT_USERS: &str = "SELECT id FROM jobs WHERE status IN ('queued', 'running') AND spec LIKE ? ORDER BY created_at, id LIMIT ?";
/// An input's record.
pub const DELETE_INPUT: &str = "DELETE FROM inputs WHERE id = ?";
/// Inputs last uploaded before a time that no stored job names, oldest
/// first.
pub const UNUSED_INPUTS: &str = "SELECT id FROM inputs WHERE used_at < ? AND NOT EXISTS (SELECT 1 FROM jobs WHERE jobs.spec LIKE '%' || inputs.id || '%') ORDER BY used_at, id";

/// The LIKE pattern of the jobs that name input `id`.
pub fn input_pattern(id: &str) -> String {
    format!("%{id}%")
}

/// Jobs by status, for [`super::transition::counts`].
pub const COUNT_BY_STATUS: &str = "SELECT status, COUNT(*) FROM jobs GROUP BY status";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::store::Status;

    #[test]
    fn one_filter_in_both_styles() {
        let f = ListFilter {
            statuses: vec![Status::Queued, Status::Running],
            name_prefix: Some("x".into()),
            created_after: Some(5),
            limit: 10,
            ..Default::default()
        };
        let cursor = Some((7, "j".to_string()));
        let q = page(Placeholders::Question, &f, cursor.clone());
        let d = page(Placeholders::Dollar, &f, cursor);
        assert_eq!(q.args, d.args);
        assert_eq!(q.args.len(), 9);
        assert_eq!(q.sql.matches('?').count(), 9);
        for n in 1..=9 {
            assert!(d.sql.contains(&format!("${n}")), "{}", d.sql);
        }
        assert!(!d.sql.contains('?'));
        assert!(d.sql.ends_with("LIMIT $9"), "{}", d.sql);
        let c = count(Placeholders::Dollar, &ListFilter::default());
        assert_eq!(
            (c.sql.as_str(), c.args.len()),
            ("SELECT COUNT(*) FROM jobs WHERE 1 = 1", 0)
        );
    }
}
