//! One defender as the coordinator knows it: its token, its parameters, the lease it holds,
//! the offer in flight, what the plan wants of it, and where it stands.

use barrier::{Law, Segment, Vec2};
use protocol::messages::{AgentAlarms, Grant, Lateness, Lease};

use crate::fit::Measured;

/// How long a vanished liveliness token is given to come back before its defender counts as
/// lost, on the coordinator's clock, s. A token also vanishes when a link flaps and
/// reconnects; a crash is alarmed at once and re-planned this much later. A shorter grace
/// re-plans sooner and mistakes flaps for losses (the flaps measured: docs/performance.md).
pub const GONE_GRACE: f64 = 0.25;

/// The life of a defender's liveliness token, as the coordinator has seen it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) enum Token {
    /// Not seen yet: the defender announced itself, or told its state, before its token
    /// arrived here. It is not planned for.
    #[default]
    Unseen,
    /// Present: the defender guards what it holds.
    Present,
    /// Vanished at `since` (the coordinator's clock) and not back yet: its stretch counts as
    /// unguarded at once, but it keeps its place in the plan until the token has stayed away
    /// for [`GONE_GRACE`].
    Vanished { since: f64 },
}

/// A lease issued and not answered yet.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Offer {
    pub lease: Lease,
    /// The run time it was (last) sent.
    pub sent_at: f64,
}

/// Where a defender stands.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) enum Deployment {
    /// Not on the perimeter yet: the planner may put it on any side.
    #[default]
    Undeployed,
    /// On its side (a pose arrived, or it held a lease when this coordinator took charge):
    /// it cannot be moved to another side. `at` is its latest position, once a pose came.
    Deployed { at: Option<Vec2> },
}

/// A planned stretch: the lease terms and the law they make.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Target {
    pub grant: Grant,
    pub law: Law,
}

/// A defender's announced top speed `v_D`, guard half-length `s` and acceleration (`None`:
/// instant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Params {
    pub max_speed: f64,
    pub guard: f64,
    pub max_accel: Option<f64>,
}

/// One defender as the coordinator knows it.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Member {
    pub token: Token,
    /// From its announcement or its state; unknown until then.
    pub params: Option<Params>,
    /// The lease it acts under: the last one it accepted.
    pub held: Option<Lease>,
    /// A lease issued to it and not yet answered.
    pub offer: Option<Offer>,
    /// What the current plan wants it to hold (`None`: nothing).
    pub target: Option<Target>,
    /// Whether the target still waits to be issued (until switching is safe).
    pub pending: bool,
    pub deployment: Deployment,
    /// Why it refused its last lease.
    pub refusal: Option<String>,
    /// Its driver's latest report on the age of what it executes, and when it came (the
    /// coordinator's clock).
    pub lateness: Option<(Lateness, f64)>,
    /// Its agent's latest report of its own alarms, and when it came (the coordinator's clock).
    pub alarms: Option<(AgentAlarms, f64)>,
    /// When it was last asked for its state because its parameters were unknown (the
    /// coordinator's clock).
    pub asked_at: Option<f64>,
    /// What its loop was measured to need of a lease, from its driver's reports.
    pub measured: Measured,
}

impl Member {
    /// Its token has been seen and it is not lost: it is planned for.
    pub fn seen(&self) -> bool {
        !matches!(self.token, Token::Unseen)
    }

    pub fn plannable(&self) -> bool {
        self.seen() && self.params.is_some()
    }

    /// Whether its token is present now: only then does it guard what it holds.
    pub fn token_present(&self) -> bool {
        matches!(self.token, Token::Present)
    }

    pub fn deployed(&self) -> bool {
        matches!(self.deployment, Deployment::Deployed { .. })
    }

    /// Its latest position, once deployed and a pose came.
    pub fn position(&self) -> Option<Vec2> {
        match self.deployment {
            Deployment::Deployed { at } => at,
            Deployment::Undeployed => None,
        }
    }

    /// The grant it is planned for, else the one it holds.
    fn grant(&self) -> Option<&Grant> {
        self.target.as_ref().map(|t| &t.grant).or_else(|| self.held.as_ref()?.grant.as_ref())
    }

    /// Where it stands for a re-plan: the side, layer and stretch planned for it once deployed,
    /// else the lease it holds (a defender that came back tells its lease before it is given a
    /// target, or a pose); `None` for a spare.
    pub fn standing(&self) -> Option<(usize, usize, Segment)> {
        let grant = self.target.as_ref().filter(|_| self.deployed()).map(|t| &t.grant);
        let grant = grant.or_else(|| self.held.as_ref()?.grant.as_ref())?;
        let (side, segment) = crate::coverage::stretch_of(grant);
        Some((side, grant.layer as usize, segment))
    }

    /// The side and layer of its stretch (planned, else held); `None` without one.
    pub fn stands_on(&self) -> Option<(usize, usize)> {
        self.grant().map(|g| (g.side as usize, g.layer as usize))
    }

    /// The length of its stretch (planned, else held), m.
    pub fn stretch_length(&self) -> Option<f64> {
        self.grant().map(|g| (Vec2::from(g.to) - Vec2::from(g.from)).norm())
    }

    /// Its agent's own alarms, when they are about the lease it holds (a report about an older
    /// lease says nothing of the new one).
    pub fn alarms_in_force(&self) -> Option<&AgentAlarms> {
        let (report, _) = self.alarms.as_ref()?;
        (report.epoch.is_some() && report.epoch == self.held.as_ref().map(|l| l.epoch)).then_some(report)
    }

    /// Whether its token has stayed away for the grace at `now`.
    pub fn lost_at(&self, now: f64) -> bool {
        matches!(self.token, Token::Vanished { since } if now - since >= GONE_GRACE)
    }
}
