//! The view's HTTP side: the page at `/`, the snapshot at `/state.json`, and the snapshots as
//! server-sent events at `/events`. Each handler reads the newest snapshot from a watch
//! channel: a browser that connects late gets the current one at once, and a slow one skips to
//! the newest instead of building a backlog. Dropping the channel's sender ends every event
//! stream and the server.

use std::convert::Infallible;
use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse};
use axum::routing::get;
use axum::Router;
use futures::Stream;
use tokio::net::TcpListener;
use tokio::sync::watch;

/// The page: one file, its script and style inline.
const PAGE: &str = include_str!("page.html");

/// The newest snapshot, as JSON text.
pub type Latest = watch::Receiver<Arc<str>>;

/// Serves the view on `listener` until the sender of `latest` is dropped.
pub async fn serve(listener: TcpListener, latest: Latest) -> anyhow::Result<()> {
    let mut closed = latest.clone();
    let app = Router::new()
        .route("/", get(page))
        .route("/state.json", get(state_json))
        .route("/events", get(events))
        .with_state(latest);
    axum::serve(listener, app)
        .with_graceful_shutdown(async move { while closed.changed().await.is_ok() {} })
        .await
        .map_err(|err| anyhow::anyhow!("serving the view: {err}"))
}

async fn page() -> impl IntoResponse {
    ([(header::CACHE_CONTROL, "no-store")], Html(PAGE))
}

async fn state_json(State(latest): State<Latest>) -> impl IntoResponse {
    let body = latest.borrow().to_string();
    ([(header::CONTENT_TYPE, "application/json"), (header::CACHE_CONTROL, "no-store")], body)
}

/// The current snapshot at once, then each new one as it is published.
async fn events(State(latest): State<Latest>) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let stream = futures::stream::unfold((latest, true), |(mut rx, first)| async move {
        if !first && rx.changed().await.is_err() {
            return None;
        }
        let data = rx.borrow_and_update().to_string();
        Some((Ok(Event::default().data(data)), (rx, false)))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}
