//! Asking: a Zenoh query whose replies are decoded as every received payload is
//! ([`decode_sample`]: by their encoding, with the protocol's decoders). Queries
//! are sent with `CongestionControl::Drop` and the lane of the replies they ask for: a reply
//! travels with its query's QoS, so a querier that stops reading never holds the replier.

use std::time::Duration;

use anyhow::anyhow;
use protocol::Message;
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Session;

use super::inbox::decode_sample;
use super::session::one_line;
use super::wire::query_priority;

/// Queries `key` and returns every reply that decodes as `M`, waiting at most `timeout`.
/// Replies that do not decode are logged and skipped; so is one that names another defender
/// than its reply key (an agent answers only for itself: `protocol::decode_payload`).
pub async fn query_all<M: Message>(
    session: &Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<M>> {
    let replies = session
        .get(key)
        .target(QueryTarget::All)
        .consolidation(ConsolidationMode::None)
        .congestion_control(CongestionControl::Drop)
        .priority(query_priority(M::KIND))
        .timeout(timeout)
        .await
        .map_err(|err| anyhow!("cannot query {key}: {}", one_line(&err.to_string())))?;
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        match reply.into_result() {
            Ok(sample) => match decode_sample::<M>(&sample) {
                Ok(msg) => out.push(msg),
                Err(err) => {
                    tracing::warn!(key = sample.key_expr().as_str(), error = %err, "undecodable reply")
                }
            },
            Err(err) => tracing::debug!(key, error = ?err, "error reply"),
        }
    }
    Ok(out)
}
