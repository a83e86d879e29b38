use super::*;

fn job(id: &str, t: i64, name: &str) -> JobRecord {
    JobRecord {
        created_at: t,
        ..JobRecord::queued(id.into(), Some(name.into()), "{}".into(), None)
    }
}

fn ids(p: &JobPage) -> Vec<&str> {
    p.jobs.iter().map(|j| j.id.as_str()).collect()
}

fn open(name: &str) -> (std::path::PathBuf, SqliteStore) {
    let dir = std::env::temp_dir().join(format!("msm-store-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
    (dir, s)
}

fn status_event(s: &str) -> Vec<(EventKind, String)> {
    vec![(EventKind::Status, format!(r#"{{"status":"{s}"}}"#))]
}

#[test]
fn conditional_changes_pagination_filters_and_recovery() {
    let (dir, s) = open("life");
    for (i, id) in ["a", "b", "c"].iter().enumerate() {
        assert!(matches!(
            s.insert(&job(id, i as i64, if i == 0 { "x-first" } else { "y" }))
                .unwrap(),
            Inserted::New(EventRecord { seq: 1, .. })
        ));
    }
    let f = |statuses: Vec<Status>, limit, after: Option<&str>| ListFilter {
        statuses,
        limit,
        after: after.map(str::to_string),
        ..Default::default()
    };
    let page = s.list(&f(vec![], 2, None)).unwrap();
    assert_eq!((ids(&page), page.total), (vec!["c", "b"], 3));
    let page = s.list(&f(vec![], 2, Some("b"))).unwrap();
    assert_eq!((ids(&page), page.total), (vec!["a"], 3));
    // claim only from queued, once
    // the claim charges the attempt and logs it in the same commit
    let started = s.claim("b", 10).unwrap().unwrap();
    assert_eq!((started.seq, started.kind), (2, EventKind::Status));
    let data: serde_json::Value = serde_json::from_str(&started.data).unwrap();
    assert_eq!(data, serde_json::json!({"status": "running", "attempt": 1}));
    assert_eq!(s.get("b").unwrap().unwrap().attempts, 1);
    assert_eq!(s.claim("b", 10).unwrap(), None);
    assert_eq!(s.append_event("b", EventKind::Progress, "{}").unwrap(), 3);
    assert_eq!(s.events_after("b", 0, 1).unwrap().len(), 1);
    assert_eq!(s.events_after("b", 1, 10).unwrap().len(), 2);
    let running = s.list(&f(vec![Status::Running], 10, None)).unwrap();
    assert_eq!(ids(&running), ["b"]);
    // finish only from the stated status; its events in the same transaction
    assert_eq!(
        s.finish(
            "c",
            Status::Running,
            Status::Canceled,
            None,
            None,
            11,
            &status_event("canceled")
        )
        .unwrap(),
        None
    );
    let evs = s
        .finish(
            "c",
            Status::Queued,
            Status::Succeeded,
            Some("{\"r\":1}"),
            None,
            11,
            &status_event("succeeded"),
        )
        .unwrap()
        .unwrap();
    assert!(evs[0].is_terminal() && evs[0].seq == 2);
    assert_eq!(s.claim("c", 12).unwrap(), None);
    // filters: several statuses, name prefix, creation time; results not listed
    let both = s
        .list(&f(vec![Status::Queued, Status::Succeeded], 10, None))
        .unwrap();
    assert_eq!((ids(&both), both.total), (vec!["c", "a"], 2));
    assert!(both.jobs[0].result.is_none());
    let named = s
        .list(&ListFilter {
            name_prefix: Some("x-".into()),
            limit: 10,
            ..Default::default()
        })
        .unwrap();
    assert_eq!(ids(&named), ["a"]);
    let timed = s
        .list(&ListFilter {
            created_after: Some(1),
            created_before: Some(2),
            limit: 10,
            ..Default::default()
        })
        .unwrap();
    assert_eq!((ids(&timed), timed.total), (vec!["b"], 1));
    // delete: only finished
    assert_eq!(
        s.delete("b").unwrap(),
        Deleted::NotFinished(Status::Running)
    );
    assert_eq!(s.delete("zz").unwrap(), Deleted::NotFound);
    // restart: b was running; requeue keeps the attempt, drops progress
    drop(s);
    let s = SqliteStore::open(&dir.join("msm.db")).unwrap();
    assert_eq!(
        s.interrupted().unwrap(),
        vec![Interrupted {
            id: "b".into(),
            attempts: 1
        }]
    );
    let ev = s
        .requeue("b", r#"{"status":"queued"}"#, false)
        .unwrap()
        .unwrap();
    assert_eq!(ev.seq, 4);
    // the progress is dropped; queued, running, queued stay
    assert_eq!(s.events_after("b", 0, 10).unwrap().len(), 3);
    assert_eq!(s.get("b").unwrap().unwrap().attempts, 1);
    assert_eq!(
        s.queued()
            .unwrap()
            .iter()
            .map(|q| q.0.as_str())
            .collect::<Vec<_>>(),
        ["a", "b"]
    );
    // a graceful requeue refunds the attempt
    s.claim("b", 13).unwrap();
    s.requeue("b", r#"{"status":"queued"}"#, true).unwrap();
    assert_eq!(s.get("b").unwrap().unwrap().attempts, 1);
    assert_eq!(s.delete("c").unwrap(), Deleted::Gone);
    assert_eq!(s.get("c").unwrap(), None);
    assert!(s.events_after("c", 0, 10).unwrap().is_empty());
    let counts = s.count_by_status().unwrap();
    assert!(counts.contains(&(Status::Queued, 2)));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn idempotency_keys_and_retention() {
    let (dir, s) = open("keep");
    let mut first = job("k1", 1, "n");
    first.idempotency_key = Some("key".into());
    assert!(matches!(s.insert(&first).unwrap(), Inserted::New(_)));
    let mut again = job("k2", 2, "n");
    again.idempotency_key = Some("key".into());
    match s.insert(&again).unwrap() {
        Inserted::Existing(j) => assert_eq!(j.id, "k1"),
        other => panic!("{other:?}"),
    }
    assert_eq!(s.get("k2").unwrap(), None);
    // five finished at times 10..14, one still queued
    for i in 0..5 {
        let id = format!("f{i}");
        s.insert(&job(&id, 10 + i, "f")).unwrap();
        s.finish(
            &id,
            Status::Queued,
            Status::Canceled,
            None,
            None,
            10 + i,
            &status_event("canceled"),
        )
        .unwrap();
    }
    assert!(s.prune(None, None).unwrap().is_empty());
    assert_eq!(s.prune(Some(11), None).unwrap(), ["f0"]);
    assert_eq!(s.prune(None, Some(2)).unwrap(), ["f1", "f2"]);
    let left = s
        .list(&ListFilter {
            limit: 10,
            ..Default::default()
        })
        .unwrap();
    assert_eq!(ids(&left), ["f4", "f3", "k1"]);
    let _ = std::fs::remove_dir_all(&dir);
}
