//! Asking: a Zenoh query whose replies are decoded as every received payload is
//! ([`decode_sample`]: by their encoding, with the protocol's decoders). Queries
//! are sent with `CongestionControl::Drop` and the lane of the replies they ask for: a reply
//! travels with its query's QoS, so a querier that stops reading never holds the replier.

use std::time::Duration;

use anyhow::anyhow;
use protocol::messages::AgentState;
use protocol::{keys, Message};
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Session;

use super::inbox::decode_sample;
use super::session::one_line;
use super::wire::query_priority;

/// Queries `key` and returns every reply that decodes as `M`, waiting at most `timeout`.
/// Replies that do not decode are logged and skipped.
pub async fn query_all<M: Message>(
    session: &Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<M>> {
    Ok(query_keyed(session, key, timeout).await?.into_iter().map(|(_, msg)| msg).collect())
}

/// The agents' states that answer `key`, each from its own agent: a state whose reply key
/// names another defender than the state itself is dropped (see [`super::inbox::on_own_key`]).
pub async fn query_states(
    session: &Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<AgentState>> {
    let replies = query_keyed::<AgentState>(session, key, timeout).await?;
    Ok(replies
        .into_iter()
        .filter(|(reply_key, state)| {
            let own = keys::defender_of(reply_key).as_ref() == Some(&state.defender);
            if !own {
                tracing::warn!(key = reply_key.as_str(), defender = %state.defender, "dropping a state sent for another defender");
            }
            own
        })
        .map(|(_, state)| state)
        .collect())
}

/// [`query_all`] with the key of each reply.
async fn query_keyed<M: Message>(
    session: &Session,
    key: &str,
    timeout: Duration,
) -> anyhow::Result<Vec<(String, M)>> {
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
                Ok(msg) => out.push((sample.key_expr().to_string(), msg)),
                Err(err) => {
                    tracing::warn!(key = sample.key_expr().as_str(), error = %err, "undecodable reply")
                }
            },
            Err(err) => tracing::debug!(key, error = ?err, "error reply"),
        }
    }
    Ok(out)
}
