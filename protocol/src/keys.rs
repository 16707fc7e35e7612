//! Every Zenoh key expression of the project, built here and nowhere else: one documented
//! function per key.
//!
//! All keys live under `perimeter/{site}/`, so several deployments can share routers. They
//! are grouped by **who publishes** (or who declares the queryable or token), so that a
//! router's access-control rules can give each kind of process exactly its keys:
//!
//! | publisher | keys |
//! |---|---|
//! | tracker or sim bridge | [`intruder`] |
//! | robot driver or sim bridge | [`pose`], [`lateness`] |
//! | agent | [`agent_announce`], [`agent_command`], [`agent_ack`], the [`agent_state`] queryable, the [`alive_agent`] token |
//! | coordinator | [`lease`], [`plan`], [`alarms`], the [`status`] and [`forget`] queryables, the [`alive_coordinator`] token |
//! | sim bridge | [`sim_world`], [`sim_clock`], [`sim_report`], the [`alive_sim`] token (and [`lateness`]) |
//!
//! The plural functions ([`poses`], [`agent_commands`], ...) are the wildcard forms that a
//! subscriber uses to hear every defender at once; [`defender_of`] recovers the defender
//! from a key such a subscriber receives. Names are validated by their types ([`Site`],
//! [`DefenderId`], [`CoordinatorName`]), so building a key cannot fail.

pub use crate::names::{CoordinatorName, DefenderId, KeyError, Site, MAX_NAME_LEN};

/// The first chunk of every key of the project.
pub const ROOT: &str = "perimeter";

fn site_key(site: &Site, rest: &str) -> String {
    format!("{ROOT}/{site}/{rest}")
}

/// `perimeter/{site}/intruder`: the intruder's position, published by the tracker (or the sim
/// bridge) as `IntruderSample`.
pub fn intruder(site: &Site) -> String {
    site_key(site, "intruder")
}

/// `perimeter/{site}/pose/{id}`: a defender's position, published by its robot driver (or the
/// sim bridge) as `Pose`.
pub fn pose(site: &Site, id: &DefenderId) -> String {
    site_key(site, &format!("pose/{id}"))
}

/// `perimeter/{site}/pose/*`: every defender's [`pose`].
pub fn poses(site: &Site) -> String {
    site_key(site, "pose/*")
}

/// `perimeter/{site}/lateness/{id}`: how old the information behind what a defender executes
/// is, published by its robot driver (or the sim bridge) as `Lateness`.
pub fn lateness(site: &Site, id: &DefenderId) -> String {
    site_key(site, &format!("lateness/{id}"))
}

/// `perimeter/{site}/lateness/*`: every defender's [`lateness`].
pub fn lateness_all(site: &Site) -> String {
    site_key(site, "lateness/*")
}

fn agent_key(site: &Site, id: &str, leaf: &str) -> String {
    site_key(site, &format!("agent/{id}/{leaf}"))
}

/// `perimeter/{site}/agent/{id}/announce`: the agent tells the coordinator it exists (or is
/// leaving), as `Announce`.
pub fn agent_announce(site: &Site, id: &DefenderId) -> String {
    agent_key(site, id.as_str(), "announce")
}

/// `perimeter/{site}/agent/*/announce`: every agent's [`agent_announce`].
pub fn agent_announces(site: &Site) -> String {
    agent_key(site, "*", "announce")
}

/// `perimeter/{site}/agent/{id}/command`: the agent's control for the driver (or the sim
/// bridge), as `Command`.
pub fn agent_command(site: &Site, id: &DefenderId) -> String {
    agent_key(site, id.as_str(), "command")
}

/// `perimeter/{site}/agent/*/command`: every agent's [`agent_command`].
pub fn agent_commands(site: &Site) -> String {
    agent_key(site, "*", "command")
}

/// `perimeter/{site}/agent/{id}/alarms`: the agent's own alarms, what its monitors find of the
/// premises of its guarantee, as `AgentAlarms`.
pub fn agent_alarms(site: &Site, id: &DefenderId) -> String {
    agent_key(site, id.as_str(), "alarms")
}

/// `perimeter/{site}/agent/*/alarms`: every agent's [`agent_alarms`].
pub fn agent_alarms_all(site: &Site) -> String {
    agent_key(site, "*", "alarms")
}

/// `perimeter/{site}/agent/{id}/ack`: the agent accepts or refuses a lease, as `LeaseAck`.
pub fn agent_ack(site: &Site, id: &DefenderId) -> String {
    agent_key(site, id.as_str(), "ack")
}

/// `perimeter/{site}/agent/*/ack`: every agent's [`agent_ack`].
pub fn agent_acks(site: &Site) -> String {
    agent_key(site, "*", "ack")
}

/// `perimeter/{site}/agent/{id}/state`: a queryable declared by the agent; it replies
/// `AgentState`.
pub fn agent_state(site: &Site, id: &DefenderId) -> String {
    agent_key(site, id.as_str(), "state")
}

/// `perimeter/{site}/agent/*/state`: query every agent's [`agent_state`] at once.
pub fn agent_states(site: &Site) -> String {
    agent_key(site, "*", "state")
}

/// `perimeter/{site}/lease/{id}`: the coordinator grants (or revokes) a defender's stretch, as
/// `Lease`.
pub fn lease(site: &Site, id: &DefenderId) -> String {
    site_key(site, &format!("lease/{id}"))
}

/// `perimeter/{site}/lease/*`: every defender's [`lease`].
pub fn leases(site: &Site) -> String {
    site_key(site, "lease/*")
}

/// `perimeter/{site}/plan`: the coordinator's whole assignment, as `PlanAnnouncement`.
pub fn plan(site: &Site) -> String {
    site_key(site, "plan")
}

/// `perimeter/{site}/alarms`: the stretches no defender covers with the guarantee, published by
/// the coordinator as `Alarms`.
pub fn alarms(site: &Site) -> String {
    site_key(site, "alarms")
}

/// `perimeter/{site}/status`: a queryable declared by the coordinator; it replies
/// `StatusReport` (what `perimeter status` prints).
pub fn status(site: &Site) -> String {
    site_key(site, "status")
}

/// `perimeter/{site}/forget/{id}`: a queryable declared by the coordinator (on [`forgets`]); a
/// query forgets departed defender `id` (`perimeter forget`), and the reply is `Forgotten`.
pub fn forget(site: &Site, id: &DefenderId) -> String {
    site_key(site, &format!("forget/{id}"))
}

/// `perimeter/{site}/forget/*`: the coordinator's [`forget`] queryable, for every defender.
pub fn forgets(site: &Site) -> String {
    site_key(site, "forget/*")
}

/// `perimeter/{site}/sim/world`: the simulated world at each tick (the intruder sample and every
/// pose), published by the sim bridge as `World` in place of [`intruder`] and [`pose`].
pub fn sim_world(site: &Site) -> String {
    site_key(site, "sim/world")
}

/// `perimeter/{site}/sim/clock`: the run clock, published by the sim bridge as `SimClock`.
pub fn sim_clock(site: &Site) -> String {
    site_key(site, "sim/clock")
}

/// `perimeter/{site}/sim/report`: the sim bridge's final report, as `SimReportMsg`.
pub fn sim_report(site: &Site) -> String {
    site_key(site, "sim/report")
}

/// `perimeter/{site}/alive/agent/{id}`: the liveliness token an agent holds while it runs.
pub fn alive_agent(site: &Site, id: &DefenderId) -> String {
    site_key(site, &format!("alive/agent/{id}"))
}

/// `perimeter/{site}/alive/agent/*`: every agent's [`alive_agent`] token (the roster).
pub fn alive_agents(site: &Site) -> String {
    site_key(site, "alive/agent/*")
}

/// `perimeter/{site}/alive/coordinator/{name}`: the liveliness token a coordinator holds while
/// it runs.
pub fn alive_coordinator(site: &Site, name: &CoordinatorName) -> String {
    site_key(site, &format!("alive/coordinator/{name}"))
}

/// `perimeter/{site}/alive/coordinator/*`: every coordinator's [`alive_coordinator`] token.
pub fn alive_coordinators(site: &Site) -> String {
    site_key(site, "alive/coordinator/*")
}

/// `perimeter/{site}/alive/sim`: the liveliness token the sim bridge holds while it runs.
pub fn alive_sim(site: &Site) -> String {
    site_key(site, "alive/sim")
}

/// `perimeter/{site}/**`: every key of the site (for tests and tools).
pub fn everything(site: &Site) -> String {
    site_key(site, "**")
}

/// The defender a per-defender key is about: `{id}` of a [`pose`], [`lease`], [`lateness`],
/// [`forget`], agent ([`agent_announce`], [`agent_command`], [`agent_ack`], [`agent_state`]) or
/// [`alive_agent`] key of any valid site. `None` for any other key, or when the site or id is not a valid name.
pub fn defender_of(key: &str) -> Option<DefenderId> {
    let chunks: Vec<&str> = key.split('/').collect();
    let id = match chunks.as_slice() {
        [ROOT, _, "pose" | "lease" | "lateness" | "forget", id] => id,
        [ROOT, _, "agent", id, "announce" | "command" | "ack" | "state" | "alarms"] => id,
        [ROOT, _, "alive", "agent", id] => id,
        _ => return None,
    };
    Site::new(chunks[1]).ok()?;
    DefenderId::new(*id).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn site() -> Site {
        Site::new("north").expect("valid site")
    }

    fn d1() -> DefenderId {
        DefenderId::new("d1").expect("valid id")
    }

    /// Zenoh's matching for the two wildcards this module uses: `*` is exactly one chunk,
    /// `**` any number of chunks (including none).
    fn matches(pattern: &str, key: &str) -> bool {
        fn go(p: &[&str], k: &[&str]) -> bool {
            match (p.first(), k.first()) {
                (None, None) => true,
                (Some(&"**"), _) => go(&p[1..], k) || (!k.is_empty() && go(p, &k[1..])),
                (Some(&"*"), Some(_)) => go(&p[1..], &k[1..]),
                (Some(a), Some(b)) => a == b && go(&p[1..], &k[1..]),
                _ => false,
            }
        }
        let p: Vec<&str> = pattern.split('/').collect();
        let k: Vec<&str> = key.split('/').collect();
        go(&p, &k)
    }

    fn concrete_keys() -> Vec<String> {
        let (s, id) = (site(), d1());
        let coordinator = CoordinatorName::new("c-1").expect("valid name");
        vec![
            intruder(&s),
            pose(&s, &id),
            lateness(&s, &id),
            agent_announce(&s, &id),
            agent_command(&s, &id),
            agent_ack(&s, &id),
            agent_state(&s, &id),
            agent_alarms(&s, &id),
            lease(&s, &id),
            plan(&s),
            alarms(&s),
            status(&s),
            forget(&s, &id),
            sim_world(&s),
            sim_clock(&s),
            sim_report(&s),
            alive_agent(&s, &id),
            alive_coordinator(&s, &coordinator),
            alive_sim(&s),
        ]
    }

    #[test]
    fn every_key_has_the_documented_form() {
        let expected = [
            "perimeter/north/intruder",
            "perimeter/north/pose/d1",
            "perimeter/north/lateness/d1",
            "perimeter/north/agent/d1/announce",
            "perimeter/north/agent/d1/command",
            "perimeter/north/agent/d1/ack",
            "perimeter/north/agent/d1/state",
            "perimeter/north/agent/d1/alarms",
            "perimeter/north/lease/d1",
            "perimeter/north/plan",
            "perimeter/north/alarms",
            "perimeter/north/status",
            "perimeter/north/forget/d1",
            "perimeter/north/sim/world",
            "perimeter/north/sim/clock",
            "perimeter/north/sim/report",
            "perimeter/north/alive/agent/d1",
            "perimeter/north/alive/coordinator/c-1",
            "perimeter/north/alive/sim",
        ];
        assert_eq!(concrete_keys(), expected);
    }

    #[test]
    fn wildcards_have_the_documented_form() {
        let s = site();
        assert_eq!(poses(&s), "perimeter/north/pose/*");
        assert_eq!(lateness_all(&s), "perimeter/north/lateness/*");
        assert_eq!(agent_announces(&s), "perimeter/north/agent/*/announce");
        assert_eq!(agent_commands(&s), "perimeter/north/agent/*/command");
        assert_eq!(agent_acks(&s), "perimeter/north/agent/*/ack");
        assert_eq!(agent_states(&s), "perimeter/north/agent/*/state");
        assert_eq!(agent_alarms_all(&s), "perimeter/north/agent/*/alarms");
        assert_eq!(leases(&s), "perimeter/north/lease/*");
        assert_eq!(forgets(&s), "perimeter/north/forget/*");
        assert_eq!(alive_agents(&s), "perimeter/north/alive/agent/*");
        assert_eq!(alive_coordinators(&s), "perimeter/north/alive/coordinator/*");
        assert_eq!(everything(&s), "perimeter/north/**");
    }

    type PerDefender = fn(&Site, &DefenderId) -> String;

    /// Every per-defender key with the wildcard over all defenders: one list, so that a key
    /// added here is checked by every test of per-defender keys.
    fn per_defender(s: &Site) -> [(String, PerDefender); 9] {
        [
            (poses(s), pose),
            (lateness_all(s), lateness),
            (agent_announces(s), agent_announce),
            (agent_commands(s), agent_command),
            (agent_acks(s), agent_ack),
            (agent_states(s), agent_state),
            (agent_alarms_all(s), agent_alarms),
            (leases(s), lease),
            (forgets(s), forget),
        ]
    }

    #[test]
    fn each_wildcard_matches_its_own_keys_and_no_other() {
        let s = site();
        let d2 = DefenderId::new("d_2").expect("valid id");
        let c = CoordinatorName::new("c-1").expect("valid name");
        let cases = per_defender(&s);
        let mut all = concrete_keys();
        all.push(alive_agent(&s, &d2));
        for (wildcard, single) in &cases {
            for key in &all {
                let own = *key == single(&s, &d1()) || *key == single(&s, &d2);
                assert_eq!(matches(wildcard, key), own, "{wildcard} vs {key}");
            }
        }
        let alive: Vec<&String> = all.iter().filter(|k| matches(&alive_agents(&s), k)).collect();
        assert_eq!(alive, [&alive_agent(&s, &d1()), &alive_agent(&s, &d2)]);
        let coordinators: Vec<&String> = all.iter().filter(|k| matches(&alive_coordinators(&s), k)).collect();
        assert_eq!(coordinators, [&alive_coordinator(&s, &c)]);
    }

    #[test]
    fn everything_matches_every_key_of_its_site_only() {
        let other = Site::new("south").expect("valid site");
        for key in concrete_keys() {
            assert!(matches(&everything(&site()), &key), "{key}");
            assert!(!matches(&everything(&other), &key), "{key}");
        }
    }

    #[test]
    fn concrete_keys_are_distinct_and_free_of_wildcards() {
        let keys = concrete_keys();
        for (i, key) in keys.iter().enumerate() {
            assert!(!key.contains('*') && !key.contains("//") && !key.ends_with('/'), "{key}");
            assert!(!keys[..i].contains(key), "{key} appears twice");
        }
    }

    #[test]
    fn defender_of_reads_the_id_from_per_defender_keys() {
        let (s, id) = (site(), d1());
        let mut keys: Vec<String> = per_defender(&s).iter().map(|(_, single)| single(&s, &id)).collect();
        keys.push(alive_agent(&s, &id));
        for key in keys {
            assert_eq!(defender_of(&key), Some(id.clone()), "{key}");
        }
    }

    #[test]
    fn defender_of_refuses_other_keys() {
        let s = site();
        for key in [
            intruder(&s),
            plan(&s),
            status(&s),
            alive_sim(&s),
            poses(&s),
            agent_commands(&s),
            "perimeter/north/agent/d1/other".to_owned(),
            "perimeter/north/pose/d1/extra".to_owned(),
            "elsewhere/north/pose/d1".to_owned(),
            "perimeter/no*rth/pose/d1".to_owned(),
            "perimeter/north/pose/".to_owned(),
            String::new(),
        ] {
            assert_eq!(defender_of(&key), None, "{key}");
        }
    }
}
