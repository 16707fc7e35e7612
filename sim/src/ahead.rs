//! The intruders stepped ahead of the defenders, on a thread of their own.
//!
//! An intruder whose motion does not react to the defenders (a Lissajous curve, waypoints, a
//! replayed track: everything but an adversary and a pincer) follows a path fixed from the
//! start, and stepping it is the longest chain of dependent arithmetic in a step (the paper's
//! curve: RK4 with step doubling, a square root and a division in every stage). So the offline
//! simulator steps those motions on a second thread, ahead of the defenders, and hands their
//! positions over in chunks; the defenders' thread moves each intruder to its next position
//! ([`Simulation::advance_to`]). Each motion is stepped by the same code with the same `dt`,
//! tick after tick, so every position is the one that stepping it in line gives, to the last bit.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::Scope;

use barrier::Vec2;

use crate::motion::IntruderMotion;
use crate::world::Simulation;

/// Ticks per chunk handed over: large enough that the hand-over costs nothing per tick, small
/// enough that the defenders' thread starts at once.
const CHUNK_TICKS: u64 = 512;
/// Chunks the intruders' thread may be ahead by.
const CHUNKS_AHEAD: usize = 8;

/// The positions of the intruders after each tick, coming from the thread that steps them.
pub(crate) struct Ahead {
    chunks: Receiver<Vec<Vec2>>,
    chunk: Vec<Vec2>,
    /// Where the next tick's positions start in `chunk`.
    next: usize,
    intruders: usize,
}

impl Ahead {
    /// Starts stepping the motions of `sim`'s intruders for `steps` ticks of `sim.dt()` on a
    /// thread of `scope`, which returns the stepped motions when it is done.
    pub(crate) fn start<'scope>(
        scope: &'scope Scope<'scope, '_>,
        sim: &Simulation,
        steps: u64,
    ) -> (Self, std::thread::ScopedJoinHandle<'scope, Vec<IntruderMotion>>) {
        let motions = sim.motions();
        let (sender, chunks) = sync_channel(CHUNKS_AHEAD);
        let intruders = motions.len();
        let dt = sim.dt();
        let stepper = scope.spawn(move || step_ahead(motions, dt, steps, &sender));
        (Self { chunks, chunk: Vec::new(), next: 0, intruders }, stepper)
    }

    /// The intruders' positions after the next tick, in the run's order; `None` when the
    /// stepping thread has stopped (it only stops early by panicking, which its join reports).
    pub(crate) fn next_tick(&mut self) -> Option<&[Vec2]> {
        if self.next >= self.chunk.len() {
            self.chunk = self.chunks.recv().ok()?;
            self.next = 0;
        }
        let at = self.next;
        self.next += self.intruders;
        self.chunk.get(at..at + self.intruders)
    }
}

/// Steps every motion `steps` times by `dt`, sending the positions after each tick, chunk by
/// chunk; returns the motions as they end.
fn step_ahead(
    mut motions: Vec<IntruderMotion>,
    dt: f64,
    steps: u64,
    chunks: &SyncSender<Vec<Vec2>>,
) -> Vec<IntruderMotion> {
    let mut done = 0;
    while done < steps {
        let ticks = CHUNK_TICKS.min(steps - done);
        let mut chunk = Vec::with_capacity(ticks as usize * motions.len());
        for _ in 0..ticks {
            for motion in &mut motions {
                motion.advance(dt);
                chunk.push(motion.position());
            }
        }
        if chunks.send(chunk).is_err() {
            break;
        }
        done += ticks;
    }
    motions
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{paper_intruder, paper_plan, paper_polygon};

    /// The positions handed over are those of the motion stepped in line, to the last bit,
    /// across chunk boundaries and for a run that is not a whole number of chunks.
    #[test]
    fn positions_ahead_are_those_stepped_in_line() {
        let motion = IntruderMotion::new(&paper_intruder()).unwrap();
        let sim = Simulation::new(&paper_polygon(), &paper_plan(), motion.clone(), 1e-4).unwrap();
        let steps = 3 * CHUNK_TICKS + 7;
        let mut inline = motion;
        let ended = std::thread::scope(|scope| {
            let (mut ahead, stepper) = Ahead::start(scope, &sim, steps);
            for tick in 0..steps {
                inline.advance(1e-4);
                let at = ahead.next_tick().expect("a position for every tick");
                let expected = inline.position();
                assert_eq!(
                    (at[0].x.to_bits(), at[0].y.to_bits()),
                    (expected.x.to_bits(), expected.y.to_bits()),
                    "{tick}"
                );
            }
            assert!(ahead.next_tick().is_none(), "nothing after the last tick");
            stepper.join().expect("the stepping thread ends")
        });
        assert_eq!(ended, vec![inline]);
    }
}
