//! How each kind of message travels: its priority lane, and what the network does with it
//! under congestion. One table, [`MessageKind::qos`], that the
//! Zenoh shell applies to every put and query; docs/design.md carries it with the reasons.
//!
//! # No message ever blocks
//! A router holds one transmission queue per priority towards each subscriber. A message sent
//! with Zenoh's `CongestionControl::Block` that finds one of those queues full makes the
//! router wait (up to 5 s by default) before routing anything else that arrived on the same
//! link: one subscriber that reads slowly, hangs or never reads then stalls the publisher's
//! messages to everyone. So every kind here is sent with `Drop`: a full queue towards a slow
//! subscriber drops that subscriber's copy and no other. What must arrive is made to arrive by
//! the application instead, each kind by its own means (see [`Qos::delivery`]): leases are
//! sent again until acknowledged, an acknowledgement answers every copy of a lease, the
//! coordinator asks an agent for its state when its liveliness token appears, plans and
//! status are served by queryables, and a lockstep tick is published again when its answers
//! are missing. Queries are sent with `Drop` too: their replies travel with the query's
//! congestion control.
//!
//! # Lanes
//! Zenoh gives each priority its own queue on every link, and a link sends the higher
//! priorities first. The control loop has the highest lane to itself, so that nothing else
//! (a plan, a status reply, a report) is ever sent ahead of a sample or a command.
//!
//! # No message is express
//! An express message skips batching: it takes a batch of its own, and a queue holds only two
//! batches (Zenoh's default). Towards a subscriber that reads, but more slowly than the site
//! publishes, each express message then finds the queue full and the router waits for a free
//! batch (`wait_before_drop`, 1 ms by default) before dropping it, and the waits add up on the
//! publisher's link. Batched, hundreds of small messages share one batch, and an idle link
//! still sends each at once. (Measured: docs/performance.md, "Watchers".)

use crate::codec::MessageKind;

/// A priority lane: the Zenoh priority a message kind is sent with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Lane {
    /// The control loop, every tick: intruder samples, poses, commands (Zenoh's `RealTime`).
    Loop,
    /// Membership, leases and alarms: rare, and each one changes what a defender guards
    /// (Zenoh's `InteractiveHigh`).
    Control,
    /// What people and tools read: plans, status, the run clock and report (Zenoh's `Data`).
    Report,
}

/// How a message kind travels: its lane (it is dropped under congestion and never express,
/// see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub lane: Lane,
}

impl Qos {
    const LOOP: Qos = Qos { lane: Lane::Loop };
    const CONTROL: Qos = Qos { lane: Lane::Control };
    const REPORT: Qos = Qos { lane: Lane::Report };

    /// Why a message of this kind that a congested queue drops is not lost to the run: the
    /// application's own means of delivery (documentation, and the table's test).
    pub fn delivery(kind: MessageKind) -> &'static str {
        match kind {
            MessageKind::IntruderSample | MessageKind::Pose | MessageKind::World => {
                "the next tick supersedes it; a lockstep tick is published again while answers are missing"
            }
            MessageKind::Command => {
                "the next command supersedes it; a lockstep tick is asked again while its command is missing"
            }
            MessageKind::Lease => "sent again every 0.5 s of run time until acknowledged",
            MessageKind::LeaseAck => "sent again for every copy of the lease it answers",
            MessageKind::Announce => {
                "the coordinator asks the agent's state queryable when its liveliness token appears"
            }
            MessageKind::AgentState | MessageKind::StatusReport | MessageKind::Forgotten => {
                "a reply: asked again by the querier"
            }
            MessageKind::PlanAnnouncement => "served by the coordinator's plan queryable",
            MessageKind::Alarms => {
                "published again with every change and every second, and served in the status"
            }
            MessageKind::Lateness => "published again every half second while its defender runs",
            MessageKind::AgentAlarms => "published again every half second while its agent holds a lease",
            MessageKind::SimClock => "the next clock supersedes it",
            MessageKind::SimReport => "also printed by the bridge; a lost copy loses no run",
        }
    }
}

impl MessageKind {
    /// How this kind travels.
    pub const fn qos(self) -> Qos {
        match self {
            MessageKind::IntruderSample | MessageKind::Pose | MessageKind::World | MessageKind::Command => {
                Qos::LOOP
            }
            MessageKind::Lease
            | MessageKind::LeaseAck
            | MessageKind::Announce
            | MessageKind::Alarms
            | MessageKind::Lateness
            | MessageKind::AgentAlarms => Qos::CONTROL,
            MessageKind::AgentState
            | MessageKind::PlanAnnouncement
            | MessageKind::StatusReport
            | MessageKind::Forgotten
            | MessageKind::SimClock
            | MessageKind::SimReport => Qos::REPORT,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_has_the_highest_lane_to_itself() {
        for kind in MessageKind::ALL {
            let on_loop = matches!(
                kind,
                MessageKind::IntruderSample | MessageKind::Pose | MessageKind::World | MessageKind::Command
            );
            assert_eq!(kind.qos().lane == Lane::Loop, on_loop, "{kind}");
        }
        assert!(Lane::Loop < Lane::Control && Lane::Control < Lane::Report);
    }

    #[test]
    fn every_kind_says_how_it_survives_a_drop() {
        for kind in MessageKind::ALL {
            assert!(!Qos::delivery(kind).is_empty(), "{kind}");
        }
    }
}
