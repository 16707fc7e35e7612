//! The test's own Zenoh client, in async code: its runtime, its session, the agents' state
//! asked of them; and the deadline of every await ([`within`], [`step`]), so that a router or
//! an agent that never answers fails the test with a message naming what was awaited, instead
//! of hanging the test binary until CI kills it.

use std::fmt::Display;
use std::future::IntoFuture;
use std::time::Duration;

use protocol::messages::AgentState;
use protocol::{keys, DefenderId, Site};

use super::net::client_config;

/// How long one network step of the test's client may take: opening the session, a put, a
/// declaration, a query's answer, closing.
pub const STEP: Duration = Duration::from_secs(10);

/// How long a query of the test's client waits for its replies (Zenoh's own query timeout).
pub const QUERY: Duration = Duration::from_secs(5);

/// A runtime for the test's own client, on which the test blocks.
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().enable_all().build().expect("a tokio runtime starts")
}

/// Awaits `future` for at most `timeout`; past it the test panics, naming `what`.
pub async fn within<F: IntoFuture>(what: &str, timeout: Duration, future: F) -> F::Output {
    tokio::time::timeout(timeout, future)
        .await
        .unwrap_or_else(|_| panic!("timed out after {timeout:?} waiting for {what}"))
}

/// Awaits a fallible step of the client (a Zenoh builder: open, put, declare, get, close)
/// within [`STEP`]; its value. A timeout or an error fails the test, naming `what`.
pub async fn step<T, E: Display, F: IntoFuture<Output = Result<T, E>>>(what: &str, future: F) -> T {
    within(what, STEP, future).await.unwrap_or_else(|e| panic!("{what}: {e}"))
}

/// A client session of the router at `endpoint` ([`client_config`]: multicast scouting off).
pub async fn open_client(endpoint: &str) -> zenoh::Session {
    step(&format!("the test client to connect to {endpoint}"), zenoh::open(client_config(endpoint))).await
}

/// Closes the test's session, within [`STEP`].
pub async fn close(session: zenoh::Session) {
    step("the test client to close", session.close()).await
}

/// The site of every scenario of the repository.
pub fn default_site() -> Site {
    Site::new("default").expect("`default` is a valid site")
}

/// A defender id the test names.
pub fn defender_id(id: &str) -> DefenderId {
    DefenderId::new(id).unwrap_or_else(|e| panic!("{id:?} is not a defender id: {e}"))
}

/// Agent `id`'s own state (`agent/{id}/state`), its first answer, decoded.
pub async fn agent_state(session: &zenoh::Session, site: &Site, id: &DefenderId) -> AgentState {
    let what = format!("agent {id} to answer for its state");
    let replies = step(&what, session.get(keys::agent_state(site, id)).timeout(QUERY)).await;
    let reply = step(&what, replies.recv_async()).await;
    let sample = reply.into_result().unwrap_or_else(|e| panic!("{what}: an error reply: {e:?}"));
    protocol::decode(&sample.payload().to_bytes()).unwrap_or_else(|e| panic!("agent {id}'s state: {e}"))
}
