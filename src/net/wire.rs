//! Sending: every message goes out through the protocol's one `encode` (a frame, Zenoh's
//! default encoding `zenoh/bytes`), or, for an agent that commands in JSON, as the protocol's
//! JSON form ([`protocol::codec::json`], encoding `application/json`), with the QoS its kind
//! has in the protocol's table ([`protocol::qos`]): its priority lane, batched (never
//! express), and `CongestionControl::Drop`, so that no subscriber, however slow, can hold a publisher (and
//! every other subscriber behind it) at the router. Queries are sent the same way, and their
//! replies travel with the query's QoS.

use std::marker::PhantomData;

use anyhow::anyhow;
use protocol::codec::json::Json;
use protocol::qos::{Lane, Qos};
use protocol::{encode, Message, MessageKind};
use zenoh::bytes::Encoding;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Session;

use super::session::one_line;

/// A declared publisher of one message type on one key, for the keys a process publishes on
/// at every tick (the bridge's world, an agent's commands): the key expression is declared
/// once, so each message carries a short id instead of the key, and the router routes it from
/// its cache instead of matching the key against every subscription.
pub struct Publisher<M> {
    inner: zenoh::pubsub::Publisher<'static>,
    _message: PhantomData<fn(&M)>,
}

/// Declares a publisher of `M` on `key`, with `M`'s QoS.
pub async fn publisher<M: Message>(session: &Session, key: String) -> anyhow::Result<Publisher<M>> {
    let Qos { lane } = M::KIND.qos();
    let inner = session
        .declare_publisher(key.clone())
        .priority(priority(lane))
        .express(false)
        .congestion_control(CongestionControl::Drop)
        .await
        .map_err(|err| anyhow!("cannot declare a publisher on {key}: {}", one_line(&err.to_string())))?;
    Ok(Publisher { inner, _message: PhantomData })
}

impl<M: Message> Publisher<M> {
    /// Publishes `msg` as a frame.
    pub async fn put(&self, msg: &M) -> anyhow::Result<()> {
        let sent = self.inner.put(encode(msg)).encoding(Encoding::ZENOH_BYTES).await;
        sent.map_err(|err| self.error(&err))
    }

    /// Publishes the JSON form of a message, with the encoding `application/json`.
    pub async fn put_json(&self, json: Json<M>) -> anyhow::Result<()> {
        let sent = self.inner.put(json.into_bytes()).encoding(Encoding::APPLICATION_JSON).await;
        sent.map_err(|err| self.error(&err))
    }

    fn error(&self, err: &dyn std::fmt::Display) -> anyhow::Error {
        anyhow!("cannot publish on {}: {}", self.inner.key_expr(), one_line(&err.to_string()))
    }
}

/// Publishes `msg` on `key` with its kind's QoS.
pub async fn put<M: Message>(session: &Session, key: &str, msg: &M) -> anyhow::Result<()> {
    let Qos { lane } = M::KIND.qos();
    session
        .put(key, encode(msg))
        .priority(priority(lane))
        .express(false)
        .congestion_control(CongestionControl::Drop)
        .await
        .map_err(|err| anyhow!("cannot publish on {key}: {}", one_line(&err.to_string())))
}

/// The Zenoh priority of a lane.
pub fn priority(lane: Lane) -> Priority {
    match lane {
        Lane::Loop => Priority::RealTime,
        Lane::Control => Priority::InteractiveHigh,
        Lane::Report => Priority::Data,
    }
}

/// The priority a query for replies of `kind` is sent with (its replies come back with it).
pub fn query_priority(kind: MessageKind) -> Priority {
    priority(kind.qos().lane)
}

/// The current wall-clock time in nanoseconds since the UNIX epoch, for sample timestamps.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
        .unwrap_or(0)
}

/// The age in seconds of a sample stamped `stamp_ns` (0 when the clocks disagree the other way).
pub fn age_of(stamp_ns: u64) -> f64 {
    unix_now_ns().saturating_sub(stamp_ns) as f64 * 1e-9
}
