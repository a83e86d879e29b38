//! The shared store's one listening connection: NOTIFY from any instance
//! becomes a [`Wake`] for this one's scheduler and event streams.

use std::time::Duration;

use futures_util::StreamExt;
use tokio::sync::broadcast;
use tokio_postgres::{AsyncMessage, NoTls};

use crate::service::store::Wake;

/// The listening connection: LISTEN, then turn notifications into wakes;
/// reconnect after a second if the connection drops (readers poll the store
/// meanwhile, so nothing is lost, only later).
pub(super) async fn listen(cfg: tokio_postgres::Config, wake: broadcast::Sender<Wake>) {
    loop {
        match cfg.connect(NoTls).await {
            Ok((client, mut conn)) => {
                let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
                let driver = tokio::spawn(async move {
                    let mut messages =
                        futures_util::stream::poll_fn(move |cx| conn.poll_message(cx));
                    while let Some(m) = messages.next().await {
                        match m {
                            Ok(m) => {
                                if tx.send(m).is_err() {
                                    break;
                                }
                            }
                            Err(e) => {
                                tracing::warn!("store notifications: {e}");
                                break;
                            }
                        }
                    }
                });
                match client
                    .batch_execute("LISTEN msm_queue; LISTEN msm_events;")
                    .await
                {
                    Ok(()) => {
                        // anything missed while not listening
                        let _ = wake.send(Wake::Queue);
                        while let Some(m) = rx.recv().await {
                            if let AsyncMessage::Notification(n) = m {
                                let w = match n.channel() {
                                    "msm_queue" => Wake::Queue,
                                    _ => Wake::Events(n.payload().to_string()),
                                };
                                let _ = wake.send(w);
                            }
                        }
                    }
                    Err(e) => tracing::warn!("store notifications: LISTEN failed: {e}"),
                }
                driver.abort();
            }
            Err(e) => tracing::warn!("store notifications: cannot connect: {e}"),
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
    }
}
