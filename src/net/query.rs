//! Asking: a Zenoh query whose replies are decoded with the protocol's one `decode`.

use std::time::Duration;

use anyhow::anyhow;
use protocol::{decode, Message};
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Session;

use super::session::one_line;

/// Queries `key` and returns every reply that decodes as `M`, waiting at most `timeout`.
/// Replies that do not decode are logged and skipped.
pub async fn query_all<M: Message>(
    session: &Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<M>> {
    let replies = session
        .get(key)
        .target(QueryTarget::All)
        .consolidation(ConsolidationMode::None)
        .timeout(timeout)
        .await
        .map_err(|err| anyhow!("cannot query {key}: {}", one_line(&err.to_string())))?;
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        match reply.into_result() {
            Ok(sample) => match decode::<M>(&sample.payload().to_bytes()) {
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
