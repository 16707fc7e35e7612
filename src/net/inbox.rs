//! Received samples become service events here, in one place: every payload is decoded with
//! the protocol's `decode_payload`, as the sample's Zenoh encoding says (`zenoh/bytes`: a
//! postcard frame; `application/json`: a JSON form, for the types that have one), an
//! undecodable one is dropped, counted, and logged once per key, and the rest go, in arrival
//! order, into one channel that the service loop reads.
//!
//! The callbacks run on Zenoh's threads and never call Zenoh; they only decode and forward.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::anyhow;
use protocol::{decode_payload, DecodeError, DropCounter, Encoding, Message, Received};
use tokio::sync::mpsc;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};
use zenoh::Session;

use super::session::one_line;
use super::wire::unix_now_ns;

/// The receiving side of a service: a channel of events plus the drop counters.
pub struct Inbox<E> {
    tx: mpsc::Sender<E>,
    drops: Arc<Mutex<DropCounter>>,
    overflow: Arc<AtomicU64>,
}

impl<E> Clone for Inbox<E> {
    fn clone(&self) -> Self {
        Self { tx: self.tx.clone(), drops: self.drops.clone(), overflow: self.overflow.clone() }
    }
}

impl<E: Send + 'static> Inbox<E> {
    /// An inbox whose channel holds up to `capacity` events.
    pub fn new(capacity: usize) -> (Self, mpsc::Receiver<E>) {
        let (tx, rx) = mpsc::channel(capacity);
        let inbox = Self { tx, drops: Arc::default(), overflow: Arc::default() };
        (inbox, rx)
    }

    /// Subscribes to `key`; each decodable `M` becomes `wrap(msg)` (or is ignored when `wrap`
    /// returns `None`). A message naming another defender than its key is one that does not
    /// decode (`protocol::decode_payload`): dropped and counted.
    pub async fn subscribe<M, F>(
        &self,
        session: &Session,
        key: String,
        wrap: F,
    ) -> anyhow::Result<Subscriber<()>>
    where
        M: Message + Send + 'static,
        F: Fn(M) -> Option<E> + Send + Sync + 'static,
    {
        let inbox = self.clone();
        session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                if let Some(msg) = inbox.decode::<M>(&sample) {
                    if let Some(event) = wrap(msg) {
                        inbox.push(event);
                    }
                }
            })
            .await
            .map_err(|err| anyhow!("cannot subscribe to {key}: {}", one_line(&err.to_string())))
    }

    /// Subscribes to liveliness tokens under `key` (with the tokens already alive); each
    /// appearance or disappearance becomes `wrap(alive, key)`.
    pub async fn liveliness<F>(
        &self,
        session: &Session,
        key: String,
        wrap: F,
    ) -> anyhow::Result<Subscriber<()>>
    where
        F: Fn(bool, &str) -> Option<E> + Send + Sync + 'static,
    {
        let inbox = self.clone();
        session
            .liveliness()
            .declare_subscriber(key.clone())
            .history(true)
            .callback(move |sample| {
                let alive = sample.kind() == SampleKind::Put;
                if let Some(event) = wrap(alive, sample.key_expr().as_str()) {
                    inbox.push(event);
                }
            })
            .await
            .map_err(|err| anyhow!("cannot watch liveliness of {key}: {}", one_line(&err.to_string())))
    }

    /// Decodes a sample's payload, counting and logging (once per key) what fails.
    pub fn decode<M: Message>(&self, sample: &Sample) -> Option<M> {
        match decode_sample::<M>(sample) {
            Ok(msg) => Some(msg),
            Err(err) => {
                self.count_drop(sample.key_expr().as_str(), &err);
                None
            }
        }
    }

    /// Counts an undecodable payload on `key`, logging the first one per key.
    pub fn count_drop(&self, key: &str, err: &dyn std::fmt::Display) {
        let first = self.drops.lock().map(|mut d| d.record(key)).unwrap_or(false);
        if first {
            tracing::warn!(key, error = %err, "dropping an undecodable message (logged once per key)");
        } else {
            tracing::debug!(key, error = %err, "dropping an undecodable message");
        }
    }

    /// Hands an event to the service loop. A full channel means the service is far behind:
    /// the event is dropped and counted rather than blocking Zenoh's receive thread.
    pub fn push(&self, event: E) {
        if self.tx.try_send(event).is_err() {
            let n = self.overflow.fetch_add(1, Ordering::Relaxed);
            if n == 0 {
                tracing::warn!("service inbox full: dropping events (logged once)");
            }
        }
    }

    /// Undecodable messages received so far.
    pub fn dropped(&self) -> u64 {
        self.drops.lock().map(|d| d.total()).unwrap_or(0)
    }
}

/// The message in a sample, decoded as its Zenoh encoding says: the one decoding path of every
/// received payload (subscriptions and query replies alike).
pub fn decode_sample<M: Message>(sample: &Sample) -> Result<M, DecodeError> {
    let encoding = encoding_of(sample.encoding())?;
    let received = Received { key: sample.key_expr().as_str(), at_ns: unix_now_ns() };
    decode_payload(&sample.payload().to_bytes(), encoding, &received)
}

/// The protocol's name for a Zenoh encoding; the project's own frames (Zenoh's default
/// encoding) without formatting the name.
fn encoding_of(encoding: &zenoh::bytes::Encoding) -> Result<Encoding, DecodeError> {
    if *encoding == zenoh::bytes::Encoding::ZENOH_BYTES {
        return Ok(Encoding::Postcard);
    }
    Encoding::from_zenoh(&encoding.to_string())
}
