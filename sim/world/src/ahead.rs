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
//!
//! The intruders' arrival times (4) at the ends of the stretches, which the barriers of every
//! defender need, depend on the intruders' positions alone, so this thread computes them too
//! ([`crate::simulation::Ends`]): the same function on the same positions, the same times. That
//! evens out the two threads' work: a square root and a division per end and tick leave the
//! defenders' thread, the busier one, and on the intruders' they do not wait on its chain of
//! RK4 stages, each of which waits on the one before.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::Scope;

use barrier::Vec2;

use crate::motion::IntruderMotion;
use crate::simulation::{Ends, IntrudersAhead, Simulation};

/// Ticks per chunk handed over: large enough that the hand-over costs nothing per tick, small
/// enough that the defenders' thread starts at once.
const CHUNK_TICKS: u64 = 512;
/// Chunks the intruders' thread may be ahead by.
const CHUNKS_AHEAD: usize = 8;

/// The intruders after each tick of a chunk, tick after tick: their positions and their
/// arrival times at the ends of the stretches.
#[derive(Debug, Default)]
struct Chunk {
    positions: Vec<Vec2>,
    times: Vec<f64>,
}

/// The positions of the intruders after each tick, and their arrival times at the ends of the
/// stretches from there, coming from the thread that steps them.
pub(crate) struct Ahead {
    chunks: Receiver<Chunk>,
    chunk: Chunk,
    /// The next tick in `chunk`.
    next: usize,
    intruders: usize,
    ends: usize,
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
        let ends = sim.arrival_ends().clone();
        let (sender, chunks) = sync_channel(CHUNKS_AHEAD);
        let (intruders, end_count) = (motions.len(), ends.len());
        let dt = sim.dt();
        let stepper = scope.spawn(move || step_ahead(motions, &ends, dt, steps, &sender));
        (Self { chunks, chunk: Chunk::default(), next: 0, intruders, ends: end_count }, stepper)
    }

    /// The intruders after the next tick; `None` when the stepping thread has stopped (it only
    /// stops early by panicking, which its join reports).
    pub(crate) fn next_tick(&mut self) -> Option<IntrudersAhead<'_>> {
        if self.next * self.intruders >= self.chunk.positions.len() {
            self.chunk = self.chunks.recv().ok()?;
            self.next = 0;
        }
        let tick = self.next;
        self.next += 1;
        Some(IntrudersAhead {
            intruders_at: self.chunk.positions.get(tick * self.intruders..(tick + 1) * self.intruders)?,
            arrival_times: self.chunk.times.get(tick * self.ends..(tick + 1) * self.ends)?,
        })
    }
}

/// Steps every motion `steps` times by `dt`, sending the positions after each tick and the
/// arrival times at `ends` from there, chunk by chunk; returns the motions as they end.
fn step_ahead(
    mut motions: Vec<IntruderMotion>,
    ends: &Ends,
    dt: f64,
    steps: u64,
    chunks: &SyncSender<Chunk>,
) -> Vec<IntruderMotion> {
    let mut done = 0;
    while done < steps {
        let ticks = CHUNK_TICKS.min(steps - done) as usize;
        let mut chunk = Chunk {
            positions: Vec::with_capacity(ticks * motions.len()),
            times: Vec::with_capacity(ticks * ends.len()),
        };
        for _ in 0..ticks {
            let start = chunk.positions.len();
            for motion in &mut motions {
                motion.advance(dt);
                chunk.positions.push(motion.position());
            }
            chunk.times.extend(ends.times(&chunk.positions[start..]));
        }
        if chunks.send(chunk).is_err() {
            break;
        }
        done += ticks as u64;
    }
    motions
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{paper_intruder, paper_plan, paper_polygon};

    /// The positions handed over are those of the motion stepped in line, to the last bit,
    /// across chunk boundaries and for a run that is not a whole number of chunks, and the
    /// arrival times are those from the same tick's positions.
    #[test]
    fn positions_ahead_are_those_stepped_in_line() {
        let motion = IntruderMotion::new(&paper_intruder()).unwrap();
        let sim = Simulation::new(&paper_polygon(), &paper_plan(), motion.clone(), 1e-4).unwrap();
        let ends = sim.arrival_ends().clone();
        assert!(ends.len() >= 9, "{} ends", ends.len());
        let steps = 3 * CHUNK_TICKS + 7;
        let mut inline = motion;
        let ended = std::thread::scope(|scope| {
            let (mut ahead, stepper) = Ahead::start(scope, &sim, steps);
            for tick in 0..steps {
                inline.advance(1e-4);
                let at = ahead.next_tick().expect("a position for every tick");
                let expected = inline.position();
                let bits = |v: &Vec2| (v.x.to_bits(), v.y.to_bits());
                assert_eq!(bits(&at.intruders_at[0]), bits(&expected), "{tick}");
                let expected_times: Vec<u64> = ends.times(&[expected]).map(f64::to_bits).collect();
                let times: Vec<u64> = at.arrival_times.iter().map(|t| t.to_bits()).collect();
                assert_eq!(times, expected_times, "{tick}");
            }
            assert!(ahead.next_tick().is_none(), "nothing after the last tick");
            stepper.join().expect("the stepping thread ends")
        });
        assert_eq!(ended, vec![inline]);
    }
}
