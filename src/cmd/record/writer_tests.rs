use std::cell::RefCell;
use std::io::Cursor;
use std::rc::Rc;

use super::*;
use crate::cmd::recording::reader::{read_bytes, NotMcap};
use crate::cmd::recording::Entry;
use protocol::messages::Pose;
use protocol::{encode, DefenderId};

/// An in-memory file the test can look at while the recorder writes it.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Shared {
    fn bytes(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
}

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

fn pose(defender: &str, tick: u64) -> Vec<u8> {
    let defender = DefenderId::new(defender).expect("a valid id");
    encode(&Pose { defender, tick, time: tick as f64 * 1e-3, position: [tick as f64, 1.0] })
}

/// A recording written by the recorder: `chunks` chunks closed one after the other, of 1 to
/// 60 inputs each (poses of three defenders, a liveliness change now and then, an undecodable
/// frame); the file after each chunk closed, and the file finished.
fn recorded(chunks: usize) -> (Vec<usize>, Vec<u8>) {
    let file = Shared::default();
    let mut recorder = create(file.clone(), Path::new("test.mcap")).expect("a recording starts");
    let mut ends = Vec::new();
    let mut tick = 0;
    for chunk in 0..chunks {
        for _ in 0..1 + (chunk * 37) % 60 {
            tick += 1;
            let log_time = 1_000_000 * tick;
            let input = match tick % 17 {
                0 => Input::Liveliness {
                    key: "perimeter/default/alive/agent/d2".into(),
                    alive: tick % 2 == 0,
                    log_time,
                },
                5 => Input::Frame {
                    key: "perimeter/default/junk".into(),
                    payload: vec![7; 5],
                    log_time,
                    origin: Origin::Put,
                },
                n => {
                    let defender = ["d1", "d2", "d3"][n as usize % 3];
                    let key = format!("perimeter/default/pose/{defender}");
                    Input::Frame { key, payload: pose(defender, tick), log_time, origin: Origin::Put }
                }
            };
            recorder.take(input).expect("written");
        }
        recorder.close_chunk().expect("closed");
        ends.push(file.bytes().len());
    }
    let (written, _) = recorder.finish().expect("finished");
    assert!(written.messages > chunks as u64);
    (ends, file.bytes())
}

/// The messages of the whole file, and how many of them each closed chunk ends with.
fn messages_at_each_end(ends: &[usize], whole: &[u8]) -> (Vec<Entry>, Vec<usize>) {
    let all = read_bytes(whole).expect("the finished file reads");
    assert_eq!(all.extent.stopped, None, "the finished file is finished");
    assert_eq!(all.extent.bytes_read, whole.len() as u64);
    let counts = ends
        .iter()
        .map(|&end| read_bytes(&whole[..end]).expect("a closed chunk's end reads").entries.len())
        .collect();
    (all.entries, counts)
}

#[test]
fn the_chunk_clock_is_due_a_second_after_the_chunks_first_message() {
    let start = Instant::now();
    let mut clock = ChunkClock::default();
    assert_eq!(clock.wait(start), None, "no chunk open: nothing to wait for");
    assert!(!clock.due(start + Duration::from_secs(5)));
    clock.wrote(start);
    clock.wrote(start + Duration::from_millis(700));
    assert_eq!(clock.wait(start + Duration::from_millis(400)), Some(Duration::from_millis(600)));
    assert!(!clock.due(start + Duration::from_millis(999)));
    assert!(clock.due(start + CLOSE_EVERY), "the first message counts, not the last");
    assert_eq!(clock.wait(start + Duration::from_secs(3)), Some(Duration::ZERO));
    clock.closed();
    assert_eq!(clock.wait(start + Duration::from_secs(3)), None);
}

#[test]
fn a_started_recording_is_an_mcap_file_before_its_first_message() {
    let file = Shared::default();
    let _recorder = create(file.clone(), Path::new("test.mcap")).expect("a recording starts");
    let bytes = file.bytes();
    assert!(bytes.starts_with(mcap::MAGIC), "the magic is written at once");
    let read = read_bytes(&bytes).expect("it is MCAP");
    assert!(read.entries.is_empty());
    assert_eq!(read.extent.bytes_read, bytes.len() as u64, "the header record is whole");
    let stopped = read.extent.stopped.expect("it is not finished");
    assert!(stopped.contains("ends after 1 whole records"), "{stopped}");
}

#[test]
fn a_recording_cut_anywhere_reads_the_messages_of_its_whole_chunks() {
    let (ends, whole) = recorded(12);
    let (all, at_ends) = messages_at_each_end(&ends, &whole);
    assert!(at_ends.windows(2).all(|w| w[0] < w[1]), "each chunk adds messages: {at_ends:?}");
    assert_eq!(at_ends.last(), Some(&all.len()), "every message is in a closed chunk");
    // Every cut in the data section and the data end record; in the summary (which holds no
    // message: its cuts differ only in where the framing stops), every 13th and the last two.
    let data_end = ends[ends.len() - 1] + 64;
    let cuts = (0..data_end).chain((data_end..whole.len()).step_by(13)).chain([whole.len() - 1, whole.len()]);
    let mut before = 0;
    for cut in cuts {
        let prefix = &whole[..cut];
        let read = match read_bytes(prefix) {
            Ok(read) => read,
            Err(err) => {
                let expected = if cut == 0 { NotMcap::Empty } else { NotMcap::NoMagic };
                assert_eq!(err, expected, "cut at {cut}");
                assert!(cut < mcap::MAGIC.len(), "only a cut within the magic is not MCAP: {cut}");
                continue;
            }
        };
        let n = read.entries.len();
        assert!(n >= before, "cut at {cut}: {n} messages, {before} at a shorter cut");
        before = n;
        assert_eq!(read.entries, all[..n], "cut at {cut}: the first messages, as written");
        // Every chunk closed before the cut is read, and none closed after it.
        let closed = ends.iter().filter(|&&end| end <= cut).count();
        let lower = closed.checked_sub(1).map_or(0, |k| at_ends[k]);
        let upper = at_ends.get(closed).copied().unwrap_or(all.len());
        assert!(lower <= n && n <= upper, "cut at {cut}: {n} messages, not in {lower}..={upper}");
        let extent = read.extent;
        assert_eq!(extent.file_bytes, cut as u64);
        assert!(extent.bytes_read <= cut as u64);
        match &extent.stopped {
            None => assert_eq!(cut, whole.len(), "only the whole file is finished"),
            Some(stopped) => {
                assert!(!stopped.contains('\n'), "one line: {stopped}");
                if ends.contains(&cut) {
                    assert_eq!(extent.bytes_read, cut as u64, "a cut at a chunk's end is clean: {stopped}");
                    assert!(stopped.contains("whole records, without its data end"), "{stopped}");
                }
            }
        }
    }
    assert_eq!(before, all.len());
}

#[test]
fn a_damaged_chunk_stops_the_reading_there_and_keeps_what_came_before() {
    let (ends, whole) = recorded(4);
    let (_, at_ends) = messages_at_each_end(&ends, &whole);
    let mut damaged = whole.clone();
    // A byte of the third chunk's compressed data (past its record's opcode, length and
    // header of about 50 bytes).
    damaged[ends[1] + 70] ^= 0x55;
    let read = read_bytes(&damaged).expect("still MCAP");
    assert_eq!(read.entries.len(), at_ends[1], "the first two chunks, not the damaged one");
    let stopped = read.extent.stopped.expect("reading stopped");
    assert!(stopped.contains("does not read"), "{stopped}");
    assert!(read.extent.bytes_read <= ends[2] as u64);
}
