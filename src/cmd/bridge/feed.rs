//! The bridge's event loop: what arrives from Zenoh goes into the machine, stamped with the
//! time it arrived; what the machine returns is published, in order; the machine is woken
//! when it asks. Nothing here decides anything.

use std::time::Instant;

use anyhow::bail;
use bridge::{Action, Bridge, Event, Outcome};
use protocol::messages::{Alarms, Announce, Command, Lease, LeaseAck, World};
use protocol::{keys, Now, Site};
use zenoh::pubsub::Subscriber;
use zenoh::Session;

use crate::net::wire::{publisher, put, unix_now_ns, Publisher};
use crate::net::Inbox;

/// An event and the bridge's clock when it arrived (stamped in Zenoh's callback).
type Stamped = (Event, f64);

/// The bridge's clock: seconds since the shell started it.
#[derive(Clone, Copy)]
struct Clock(Instant);

impl Clock {
    fn mono(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }

    fn now(&self) -> Now {
        self.at(self.mono())
    }

    fn at(&self, mono: f64) -> Now {
        Now { mono, unix_ns: unix_now_ns() }
    }

    fn instant(&self, mono: f64) -> tokio::time::Instant {
        tokio::time::Instant::from_std(self.0) + std::time::Duration::from_secs_f64(mono.max(0.0))
    }
}

/// Runs `machine` to the end of its run.
pub async fn run(session: &Session, site: &Site, mut machine: Bridge) -> anyhow::Result<Outcome> {
    let clock = Clock(Instant::now());
    let (inbox, mut events) = Inbox::new(1 << 16);
    let _subscribers = subscribe(session, site, &inbox, clock).await?;
    let out = Outbox { session, site, world: publisher(session, keys::sim_world(site)).await? };
    let mut wake = None;
    let mut actions = machine.handle(Event::Start, clock.now())?;
    loop {
        if out.execute(actions, &mut wake).await {
            break;
        }
        actions = tokio::select! {
            received = events.recv() => {
                let Some((event, arrived)) = received else { bail!("the bridge's subscriptions closed") };
                machine.handle(event, clock.at(arrived))?
            }
            _ = tokio::time::sleep_until(clock.instant(wake.unwrap_or(0.0))), if wake.is_some() => {
                wake = None;
                machine.handle(Event::Timer, clock.now())?
            }
        };
    }
    let mut outcome = machine.finish(clock.now());
    outcome.stats.dropped = inbox.dropped();
    Ok(outcome)
}

/// Where the bridge's messages go: the world through a declared publisher (one every tick),
/// the rest as plain puts.
struct Outbox<'a> {
    session: &'a Session,
    site: &'a Site,
    world: Publisher<World>,
}

impl Outbox<'_> {
    /// Publishes what the machine returned, in order, and notes when to wake it; whether the
    /// run is over. The world goes on when the network does not: a failed put is logged.
    async fn execute(&self, actions: Vec<Action>, wake: &mut Option<f64>) -> bool {
        let (session, site) = (self.session, self.site);
        let mut finished = false;
        for action in actions {
            let sent = match action {
                Action::World(world) => self.world.put(&world).await,
                Action::Clock(clock) => put(session, &keys::sim_clock(site), &clock).await,
                Action::Lateness(report) => {
                    put(session, &keys::lateness(site, &report.defender), &report).await
                }
                Action::WakeAt(at) => {
                    *wake = Some(at);
                    Ok(())
                }
                Action::Finished => {
                    finished = true;
                    Ok(())
                }
            };
            if let Err(err) = sent {
                tracing::warn!(error = %err, "cannot publish");
            }
        }
        finished
    }
}

/// The bridge's subscriptions, all into one inbox so that their order is kept.
async fn subscribe(
    session: &Session,
    site: &Site,
    inbox: &Inbox<Stamped>,
    clock: Clock,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    let stamp = move |event: Event| (event, clock.mono());
    Ok(vec![
        // A defender's message counts only on its own key.
        inbox
            .subscribe(session, keys::agent_commands(site), move |c: Command| Some(stamp(Event::Command(c))))
            .await?,
        inbox.subscribe(session, keys::leases(site), move |l: Lease| Some(stamp(Event::Lease(l)))).await?,
        inbox
            .subscribe(session, keys::agent_acks(site), move |a: LeaseAck| Some(stamp(Event::Ack(a))))
            .await?,
        inbox
            .subscribe(session, keys::agent_announces(site), move |a: Announce| {
                a.leaving.then(|| stamp(Event::Leaving(a.defender)))
            })
            .await?,
        inbox.subscribe(session, keys::alarms(site), move |a: Alarms| Some(stamp(Event::Alarms(a)))).await?,
        inbox
            .liveliness(session, keys::alive_agents(site), move |alive, key| {
                keys::defender_of(key).map(|defender| stamp(Event::Liveliness { defender, alive }))
            })
            .await?,
    ])
}
