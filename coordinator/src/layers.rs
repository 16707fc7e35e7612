//! Which intruder each layer follows (docs/multi-intruder.md).
//!
//! A plan for `k` intruders has `k` layers, each a complete cover. Each layer follows one
//! intruder: every lease of the layer names it, and its defenders answer that track only. The
//! guarantee holds for an intruder exactly while a layer follows it, so this module decides:
//!
//! - **Tracks.** An intruder is a *track* while its samples keep coming; one silent for
//!   [`TRACK_EXPIRES`] of the coordinator's clock has vanished.
//! - **Following.** At the start layer `j` follows the scenario's intruder `j` (the first `k`
//!   in file order, as the offline simulator pairs them), so a run whose tracks are the
//!   scenario's needs no switch at all.
//! - **Switching.** A track that no layer follows is given a *free* layer: one whose intruder
//!   is not a live track, or is followed by an earlier layer too (a scenario of fewer intruders
//!   than layers doubles them), the one the scenario pairs with it if that is free. The layer does
//!   not follow it at once: the switch is *pending* until every defender of the layer is inside
//!   its safe set `C_i` for the new intruder (the rule of lease changes), and alarmed as
//!   `switching` meanwhile. A pending switch is dropped if its track vanishes, or if the
//!   layer's own intruder comes back.
//! - **A partial layer** (`intruder.partial_layer`) is the last layer. A track that only the
//!   partial layer follows is guaranteed on its stretches alone, so when a complete layer is
//!   free it is switched to that track too, by the same safe rule, and the partial layer is then
//!   free for the next track.
//! - **Outnumbered.** A track with no layer at all (more tracks than layers) is alarmed as
//!   `outnumbered` over the whole perimeter. So is an intruder the scenario declares beyond
//!   the layers before its first sample arrives: it may cross before it is seen, and a miss
//!   must never come unannounced. (An intruder the scenario does not declare cannot be alarmed
//!   before its first sample: nothing is known of it.)
//!
//! The coordinator checks the safe sets (it knows the defenders); this module only keeps the
//! bookkeeping, so it is tested on its own.

use std::collections::BTreeMap;

use barrier::Vec2;
use protocol::IntruderId;

/// Seconds of the coordinator's clock after which a track without a new sample has vanished.
pub const TRACK_EXPIRES: f64 = 1.0;

/// Seconds a track must have been live before it may take a free layer. Tracks come back
/// together after a pause (a lockstep world that waited, a tracker that stalled), one sample
/// at a time: without this, a track with no layer that comes back a moment before a layer's
/// own intruder would take that layer from it.
pub const TRACK_SETTLES: f64 = 0.05;

/// A track: since when it has been live, and when its intruder was last seen (the
/// coordinator's clock).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    since: f64,
    seen_at: f64,
}

/// What each layer follows and is switching to, and the live tracks.
#[derive(Debug, Clone, PartialEq)]
pub struct Layers {
    /// Per layer, the intruder its leases name.
    following: Vec<IntruderId>,
    /// Per layer, the track it is to follow once its defenders are inside their safe sets.
    switching: Vec<Option<IntruderId>>,
    tracks: BTreeMap<IntruderId, Track>,
    /// Where every intruder ever seen was last seen, vanished tracks too: the best knowledge
    /// of where it is, for the safe-set checks.
    last_seen: BTreeMap<IntruderId, Vec2>,
    /// The scenario's intruders in file order, with where each starts: layer `j` prefers
    /// intruder `j`, and an intruder with no track yet is planned against from its start.
    scenario: Vec<(IntruderId, Vec2)>,
    /// How many of the layers are complete covers (the first ones); the others, one at most,
    /// are partial.
    covers: usize,
    /// A track appeared since the last [`Layers::update`].
    new_track: bool,
}

impl Layers {
    /// `count` layers (at least one) for the scenario's intruders `scenario` (in file order,
    /// the first first; may be empty): layer `j` follows intruder `j mod m`, and the first
    /// intruder (`i1`) when the scenario names none.
    pub fn new(count: usize, scenario: Vec<(IntruderId, Vec2)>) -> Self {
        let count = count.max(1);
        let following = (0..count)
            .map(|j| match scenario.len() {
                0 => IntruderId::first(),
                m => scenario[j % m].0.clone(),
            })
            .collect();
        Self {
            following,
            switching: vec![None; count],
            tracks: BTreeMap::new(),
            last_seen: BTreeMap::new(),
            scenario,
            covers: count,
            new_track: false,
        }
    }

    /// [`Layers::new`] with `covers` complete layers (at least one) and a partial one after them.
    pub fn with_partial_layer(covers: usize, scenario: Vec<(IntruderId, Vec2)>) -> Self {
        let covers = covers.max(1);
        Self { covers, ..Self::new(covers + 1, scenario) }
    }

    /// How many layers.
    pub fn count(&self) -> usize {
        self.following.len()
    }

    /// The intruder layer `layer`'s leases name (the first intruder for a layer out of range).
    pub fn following(&self, layer: usize) -> IntruderId {
        self.following.get(layer).cloned().unwrap_or_else(IntruderId::first)
    }

    /// The intruders the layers follow, each once, in layer order.
    pub fn followed(&self) -> Vec<IntruderId> {
        let mut followed: Vec<IntruderId> = Vec::with_capacity(self.following.len());
        for id in &self.following {
            if !followed.contains(id) {
                followed.push(id.clone());
            }
        }
        followed
    }

    /// Layer `layer` follows `intruder`: what a lease in force says, learnt when taking charge
    /// (a layer switched under an earlier coordinator stays switched). A layer out of range is
    /// ignored.
    pub fn adopt(&mut self, layer: usize, intruder: IntruderId) {
        if let Some(following) = self.following.get_mut(layer) {
            *following = intruder;
        }
    }

    /// The intruders a layer is switching to that no layer follows yet: each is guaranteed
    /// nowhere until its switch completes (a track a partial layer follows while a complete
    /// one switches to it keeps the partial layer's stretches meanwhile).
    pub fn pending_arrivals(&self) -> Vec<IntruderId> {
        let mut arriving: Vec<IntruderId> =
            self.switching.iter().flatten().filter(|id| !self.following.contains(id)).cloned().collect();
        arriving.sort();
        arriving.dedup();
        arriving
    }

    /// The pending switches: `(layer, intruder)`.
    pub fn pending_switches(&self) -> Vec<(usize, IntruderId)> {
        self.switching.iter().enumerate().filter_map(|(j, s)| Some((j, s.clone()?))).collect()
    }

    /// Where `intruder` is: where it was last seen (its track may have vanished since), else
    /// where the scenario starts it.
    pub fn position(&self, intruder: &IntruderId) -> Option<Vec2> {
        self.last_seen
            .get(intruder)
            .copied()
            .or_else(|| self.scenario.iter().find(|(id, _)| id == intruder).map(|(_, at)| *at))
    }

    /// Where each layer's intruder is, in layer order, for the planner's detection check
    /// (layers without a known position are left out).
    pub fn positions(&self) -> Vec<Vec2> {
        self.following.iter().filter_map(|id| self.position(id)).collect()
    }

    /// A sample of `intruder` at `position`, at `now` on the coordinator's clock.
    pub fn observe(&mut self, intruder: IntruderId, position: Vec2, now: f64) {
        self.last_seen.insert(intruder.clone(), position);
        let since = self.tracks.get(&intruder).map_or(now, |t| t.since);
        self.new_track |= self.tracks.insert(intruder, Track { since, seen_at: now }).is_none();
    }

    /// Forgets the tracks silent for [`TRACK_EXPIRES`] and settles which layer goes to which
    /// track; whether any track appeared or vanished, or any switch changed, since the last
    /// update.
    pub fn update(&mut self, now: f64) -> bool {
        let before = (self.tracks.len(), self.switching.clone());
        self.tracks.retain(|_, t| now - t.seen_at < TRACK_EXPIRES);
        self.drop_dead_switches();
        self.offer_free_layers(now);
        std::mem::take(&mut self.new_track) || before != (self.tracks.len(), self.switching.clone())
    }

    /// Completes layer `layer`'s pending switch (the coordinator found every defender of the
    /// layer inside its safe set for the new intruder); the intruder it follows now.
    pub fn complete_switch(&mut self, layer: usize) -> Option<IntruderId> {
        let to = self.switching.get_mut(layer)?.take()?;
        tracing::info!(layer, intruder = %to, "layer switched");
        self.following[layer] = to.clone();
        Some(to)
    }

    /// The intruders that no layer follows or is switching to: the live tracks (there are
    /// more tracks than layers), and the scenario's intruders not seen yet, in id order.
    pub fn outnumbered(&self) -> Vec<IntruderId> {
        let unseen = self.scenario.iter().map(|(id, _)| id).filter(|id| !self.last_seen.contains_key(*id));
        let mut outnumbered: Vec<IntruderId> =
            self.tracks.keys().chain(unseen).filter(|id| !self.has_layer(id)).cloned().collect();
        outnumbered.sort();
        outnumbered.dedup();
        outnumbered
    }

    fn is_live(&self, id: &IntruderId) -> bool {
        self.tracks.contains_key(id)
    }

    fn has_layer(&self, id: &IntruderId) -> bool {
        self.following.contains(id) || self.switching.iter().flatten().any(|s| s == id)
    }

    /// Whether layer `j` may take a new track: its intruder is not live, or an earlier layer
    /// follows it as well.
    fn is_free(&self, j: usize) -> bool {
        let intruder = &self.following[j];
        !self.is_live(intruder) || self.following[..j].contains(intruder)
    }

    /// A switch whose track vanished, or whose layer's own intruder is back, is dropped.
    fn drop_dead_switches(&mut self) {
        for j in 0..self.switching.len() {
            let dead = self.switching[j].as_ref().is_some_and(|to| !self.is_live(to) || !self.is_free(j));
            if dead {
                self.switching[j] = None;
            }
        }
    }

    /// Gives each settled track without a layer a free one, in the scenario's order of
    /// intruders, then by id.
    fn offer_free_layers(&mut self, now: f64) {
        let order = |id: &IntruderId| self.scenario.iter().position(|(s, _)| s == id).unwrap_or(usize::MAX);
        let settled = |t: &Track| now - t.since >= TRACK_SETTLES;
        let mut homeless: Vec<IntruderId> = self
            .tracks
            .iter()
            .filter(|(id, t)| settled(t) && !self.has_layer(id))
            .map(|(id, _)| id.clone())
            .collect();
        homeless.sort_by_key(|id| (order(id), id.clone()));
        for track in homeless {
            let free: Vec<usize> =
                (0..self.count()).filter(|&j| self.switching[j].is_none() && self.is_free(j)).collect();
            let preferred = free.iter().copied().find(|&j| order(&track) % self.count() == j);
            let Some(j) = preferred.or(free.first().copied()) else { break };
            tracing::info!(layer = j, intruder = %track, "layer to switch to a new track");
            self.switching[j] = Some(track);
        }
        self.offer_complete_layers();
    }

    /// Gives each live track that only the partial layer follows a free complete layer.
    fn offer_complete_layers(&mut self) {
        let covers = self.covers.min(self.count());
        let on_partial_only: Vec<IntruderId> = self
            .tracks
            .keys()
            .filter(|id| {
                let complete = self.following[..covers].contains(id)
                    || self.switching[..covers].iter().flatten().any(|s| s == *id);
                !complete && self.following[covers..].contains(id)
            })
            .cloned()
            .collect();
        for track in on_partial_only {
            let free = (0..covers).find(|&j| self.switching[j].is_none() && self.is_free(j));
            let Some(j) = free else { break };
            tracing::info!(layer = j, intruder = %track, "complete layer to switch to a track the partial layer follows");
            self.switching[j] = Some(track);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(name: &str) -> IntruderId {
        IntruderId::new(name).expect("a valid id")
    }

    fn two_layers() -> Layers {
        Layers::new(2, vec![(id("i1"), Vec2::new(0.0, 9.0)), (id("i2"), Vec2::new(5.0, 9.0))])
    }

    #[test]
    fn layer_j_follows_the_scenarios_intruder_j_and_its_own_tracks_need_no_switch() {
        let mut layers = two_layers();
        assert_eq!((layers.following(0), layers.following(1)), (id("i1"), id("i2")));
        layers.observe(id("i2"), Vec2::new(5.0, 8.0), 0.0);
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.0);
        assert!(layers.update(0.1), "two tracks appeared");
        assert!(!layers.update(0.2), "tracks the layers already follow need nothing more");
        assert!(layers.pending_switches().is_empty() && layers.outnumbered().is_empty());
        assert_eq!(layers.position(&id("i2")), Some(Vec2::new(5.0, 8.0)));
        assert_eq!(layers.positions(), vec![Vec2::new(0.0, 8.0), Vec2::new(5.0, 8.0)]);
    }

    #[test]
    fn a_new_track_takes_a_layer_whose_intruder_is_gone_once_switched() {
        let mut layers = two_layers();
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.0);
        layers.observe(id("t7"), Vec2::new(2.0, 8.0), 0.0);
        assert!(layers.update(0.0));
        assert!(layers.pending_switches().is_empty(), "a track settles before it takes a layer");
        assert_eq!(layers.outnumbered(), vec![id("t7")], "and is alarmed meanwhile");
        layers.update(TRACK_SETTLES);
        assert_eq!(layers.pending_switches(), vec![(1, id("t7"))], "i2 sends nothing: its layer is free");
        assert!(layers.outnumbered().is_empty(), "a track switched to has a layer");
        assert_eq!(layers.following(1), id("i2"), "until the switch completes");
        assert_eq!(layers.complete_switch(1), Some(id("t7")));
        assert_eq!(layers.following(1), id("t7"));
        assert!(layers.pending_switches().is_empty());
    }

    #[test]
    fn more_tracks_than_layers_are_outnumbered() {
        let mut layers = Layers::new(1, vec![(id("i1"), Vec2::new(0.0, 9.0))]);
        for (name, x) in [("i1", 0.0), ("i2", 1.0), ("i3", 2.0)] {
            layers.observe(id(name), Vec2::new(x, 8.0), 0.0);
        }
        layers.update(0.0);
        assert!(layers.pending_switches().is_empty());
        assert_eq!(layers.outnumbered(), vec![id("i2"), id("i3")]);
    }

    #[test]
    fn a_declared_intruder_without_a_layer_is_outnumbered_before_it_is_seen() {
        let mut layers =
            Layers::new(1, vec![(id("i1"), Vec2::new(0.0, 9.0)), (id("i2"), Vec2::new(5.0, 9.0))]);
        assert_eq!(layers.outnumbered(), vec![id("i2")], "alarmed from the start");
        layers.observe(id("i2"), Vec2::new(5.0, 8.0), 0.0);
        layers.update(0.0);
        assert_eq!(layers.outnumbered(), vec![id("i2")], "and while its track is live");
        assert!(layers.update(TRACK_EXPIRES + 0.1), "its track vanished");
        assert!(layers.outnumbered().is_empty(), "gone once seen and vanished");
        assert!(two_layers().outnumbered().is_empty(), "a layer each: nothing to alarm");
    }

    #[test]
    fn a_track_on_the_partial_layer_gets_a_complete_layer_once_one_is_free() {
        let scenario = vec![(id("i1"), Vec2::new(0.0, 9.0)), (id("i2"), Vec2::new(5.0, 9.0))];
        let mut layers = Layers::with_partial_layer(1, scenario);
        assert_eq!((layers.following(0), layers.following(1)), (id("i1"), id("i2")));
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.0);
        layers.observe(id("i2"), Vec2::new(5.0, 8.0), 0.0);
        layers.update(TRACK_SETTLES);
        assert!(layers.pending_switches().is_empty(), "the complete layer's own intruder is live");
        layers.observe(id("i2"), Vec2::new(5.0, 7.0), 0.9);
        layers.update(TRACK_EXPIRES + 0.1);
        assert_eq!(layers.pending_switches(), vec![(0, id("i2"))], "i1 vanished: layer 0 is free");
        assert!(layers.pending_arrivals().is_empty(), "i2 keeps the partial layer meanwhile");
        assert!(layers.outnumbered().is_empty());
        assert_eq!(layers.complete_switch(0), Some(id("i2")));
        layers.observe(id("t7"), Vec2::new(2.0, 8.0), 1.2);
        layers.update(1.2 + TRACK_SETTLES);
        assert_eq!(layers.pending_switches(), vec![(1, id("t7"))], "the partial layer doubles layer 0: free");
        assert_eq!(layers.pending_arrivals(), vec![id("t7")]);
    }

    #[test]
    fn a_vanished_track_frees_its_layer_and_drops_a_switch_to_it() {
        let mut layers = Layers::new(1, vec![(id("i1"), Vec2::new(0.0, 9.0))]);
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.0);
        layers.observe(id("i2"), Vec2::new(1.0, 8.0), 0.0);
        layers.update(0.0);
        assert_eq!(layers.outnumbered(), vec![id("i2")]);
        // i1 falls silent; i2 goes on.
        layers.observe(id("i2"), Vec2::new(1.0, 7.0), 0.9);
        assert!(layers.update(TRACK_EXPIRES + 0.1));
        assert_eq!(layers.pending_switches(), vec![(0, id("i2"))], "i1's layer is free now");
        assert!(layers.outnumbered().is_empty());
        // i2 falls silent too before the switch completes: the switch is dropped.
        assert!(layers.update(0.9 + TRACK_EXPIRES + 0.1));
        assert!(layers.pending_switches().is_empty());
        assert_eq!(layers.following(0), id("i1"));
        assert_eq!(layers.position(&id("i1")), Some(Vec2::new(0.0, 8.0)), "where it was last seen");
    }

    #[test]
    fn a_switch_is_dropped_when_the_layers_own_intruder_comes_back() {
        let mut layers = Layers::new(1, vec![(id("i1"), Vec2::new(0.0, 9.0))]);
        layers.observe(id("i2"), Vec2::new(1.0, 8.0), 0.0);
        layers.update(TRACK_SETTLES);
        assert_eq!(layers.pending_switches(), vec![(0, id("i2"))]);
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.1);
        layers.update(0.1);
        assert!(layers.pending_switches().is_empty(), "the layer keeps the intruder it follows");
        assert_eq!(layers.outnumbered(), vec![id("i2")]);
    }

    /// After a pause both tracks come back one sample at a time, the one without a layer
    /// first: it must not take the layer of the one that follows a moment later.
    #[test]
    fn tracks_back_from_a_pause_keep_their_layers() {
        let mut layers = Layers::new(1, vec![(id("i1"), Vec2::new(0.0, 9.0))]);
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), 0.0);
        layers.observe(id("a"), Vec2::new(1.0, 8.0), 0.0);
        layers.update(TRACK_SETTLES);
        assert_eq!(layers.outnumbered(), vec![id("a")]);
        let back = 3.0 * TRACK_EXPIRES;
        layers.update(back - 0.01);
        assert!(layers.outnumbered().is_empty(), "during the pause both tracks vanished");
        layers.observe(id("a"), Vec2::new(1.0, 8.0), back);
        layers.update(back);
        assert!(layers.pending_switches().is_empty(), "a is back but not settled: i1's layer is not offered");
        layers.observe(id("i1"), Vec2::new(0.0, 8.0), back + 0.01);
        layers.update(back + 0.01);
        layers.update(back + TRACK_SETTLES);
        assert!(layers.pending_switches().is_empty(), "i1 keeps its layer");
        assert_eq!(layers.outnumbered(), vec![id("a")]);
    }

    #[test]
    fn a_scenario_without_intruders_follows_the_first() {
        let layers = Layers::new(0, Vec::new());
        assert_eq!(layers.count(), 1);
        assert_eq!(layers.following(0), IntruderId::first());
        assert_eq!(layers.position(&IntruderId::first()), None);
        assert!(layers.positions().is_empty());
    }
}
