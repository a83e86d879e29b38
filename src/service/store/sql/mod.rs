//! The SQL both stores speak, written once: the job columns and the decoding
//! of a row ([`row`], over a small [`Row`] trait each driver implements), the
//! list filters with the placeholder style as a parameter ([`query`]), and the
//! transitions' events and clean-ups ([`transition`]). A statement lives here
//! when SQLite and PostgreSQL run the same text; what only one dialect says
//! (leases, `FOR UPDATE SKIP LOCKED`, NOTIFY) stays in its driver.

pub mod query;
pub mod row;
pub mod transition;

pub use query::{Arg, Placeholders};
pub use row::Row;
