//! `trajectory.csv` (docs/model.md §8): the row format, a recorder that
//! writes rows as they come ([`CsvRecorder`]), and one that hands them to a
//! thread of its own to format and write while the simulation goes on
//! ([`CsvThread`]; when that thread falls behind, the simulation's thread
//! formats a batch itself instead of waiting). Both write the same bytes.
//!
//! Floats are written in the shortest form that reads back to the same
//! double (ryu's style); each column remembers its last value and text, so
//! a value that did not change since the row before (gains, flags, a
//! router's height) is copied rather than formatted again.

use super::{Event, TrajectoryLayout};
use super::{Flow, Frame, RecordError, Recorder, RouterFrame, RunLayout, SensorFrame, TRAJECTORY_FILE};
use crate::environment::TargetId;
use std::io::{self, Write};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::{Scope, ScopedJoinHandle};

/// The columns of one row that `trajectory.csv` holds.
#[derive(Debug, Clone, Copy)]
struct Row<'a> {
    t: f64,
    sensors: &'a [SensorFrame],
    routers: &'a [RouterFrame],
    connected: bool,
    /// Components and `lambda2`, in a run with a network.
    network: Option<(usize, f64)>,
    /// Per team, its current target (with a network).
    team_targets: &'a [Option<TargetId>],
    reward: f64,
    target: Option<TargetId>,
}

impl<'a> Row<'a> {
    fn of(f: &Frame<'a>) -> Self {
        Row {
            t: f.t,
            sensors: f.sensors,
            routers: f.routers,
            connected: f.connected,
            network: f.network.map(|n| (n.components, n.lambda2)),
            team_targets: f.network.map_or(&[], |n| n.team_targets),
            reward: f.reward,
            target: f.target,
        }
    }

    fn layout(&self) -> TrajectoryLayout {
        TrajectoryLayout {
            sensors: self.sensors.len(),
            routers: self.routers.len(),
            network: self.network.is_some(),
            teams: self.team_targets.len(),
        }
    }
}

/// A float's text with its comma, as the column last wrote it.
#[derive(Debug, Clone, Copy)]
struct Text {
    bits: u64,
    len: u8,
    /// The text and comma, then padding (the longest double is 24 bytes).
    bytes: [u8; 32],
}

impl Text {
    /// `x` in the shortest form that reads back to the same double, in
    /// ryu's style (`1e16`, `1e-7`), and a comma. Formatted with zmij, which
    /// finds the same digits about twice as fast and differs from ryu only
    /// in writing a positive exponent as `e+16` (a test compares the two on
    /// hundreds of thousands of doubles).
    fn of(x: f64) -> Text {
        let mut buf = zmij::Buffer::new();
        let text = buf.format(x).as_bytes();
        let mut bytes = [0u8; 32];
        // Only large magnitudes (1e16 and up) get a positive exponent.
        let len = match (x.abs() >= 1e15).then(|| text.iter().position(|&c| c == b'+')).flatten() {
            Some(plus) => {
                bytes[..plus].copy_from_slice(&text[..plus]);
                bytes[plus..text.len() - 1].copy_from_slice(&text[plus + 1..]);
                text.len() - 1
            }
            None => {
                copy_short(&mut bytes, text);
                text.len()
            }
        };
        bytes[len] = b',';
        Text { bits: x.to_bits(), len: len as u8 + 1, bytes }
    }
}

/// Copies `src` (at most 32 bytes) to the start of `dst` with two copies
/// of a fixed size that may overlap (inlined moves, not a call).
fn copy_short(dst: &mut [u8; 32], src: &[u8]) {
    let n = src.len();
    match n {
        16..=32 => {
            dst[..16].copy_from_slice(&src[..16]);
            dst[n - 16..n].copy_from_slice(&src[n - 16..]);
        }
        8..=15 => {
            dst[..8].copy_from_slice(&src[..8]);
            dst[n - 8..n].copy_from_slice(&src[n - 8..]);
        }
        _ => {
            for (d, s) in dst.iter_mut().zip(src) {
                *d = *s;
            }
        }
    }
}

/// Formats rows into a chunk of text, remembering each float column's last
/// text.
#[derive(Debug, Default)]
struct RowFormatter {
    /// The chunk: its first `at` bytes are rows not yet written; the rest
    /// is room for the next row (zero-filled once, so that a column is one
    /// fixed-size copy and a bounds check, not a vector's growth).
    chunk: Vec<u8>,
    at: usize,
    columns: Vec<Text>,
    /// The float column being written.
    column: usize,
}

/// A chunk is written out once it holds this many bytes (about 120 of the
/// paper's rows): a write of at least this size passes the run directory's
/// buffered writers ([`crate::fsio::BUFFER_BYTES`]) without a copy.
const CHUNK_BYTES: usize = crate::fsio::BUFFER_BYTES;

impl RowFormatter {
    /// The rows formatted since the last [`RowFormatter::clear`].
    fn pending(&self) -> &[u8] {
        &self.chunk[..self.at]
    }

    fn clear(&mut self) {
        self.at = 0;
    }

    /// Hands over the rows formatted so far as one text, taking `spare`
    /// (emptied) as the chunk to go on in.
    fn take(&mut self, spare: Vec<u8>) -> Vec<u8> {
        let mut text = std::mem::replace(&mut self.chunk, spare);
        text.truncate(self.at);
        self.chunk.clear();
        self.at = 0;
        text
    }

    /// Appends the header line.
    fn header(&mut self, layout: &TrajectoryLayout) {
        let line = layout.header();
        let room = self.at + line.len() + 1;
        if self.chunk.len() < room {
            self.chunk.resize(room, 0);
        }
        self.put(line.as_bytes());
        self.put(b"\n");
    }

    fn put(&mut self, bytes: &[u8]) {
        self.chunk[self.at..self.at + bytes.len()].copy_from_slice(bytes);
        self.at += bytes.len();
    }

    fn float(&mut self, x: f64) {
        if self.column == self.columns.len() {
            self.columns.push(Text::of(x));
        }
        let text = &mut self.columns[self.column];
        if text.bits != x.to_bits() {
            *text = Text::of(x);
        }
        // A copy of fixed size (no call for a few bytes); the padding is
        // overwritten by what follows.
        self.chunk[self.at..self.at + text.bytes.len()].copy_from_slice(&text.bytes);
        self.at += text.len as usize;
        self.column += 1;
    }

    fn flag(&mut self, b: bool) {
        self.put(if b { b"1," } else { b"0," });
    }

    fn number(&mut self, n: usize) {
        let mut buf = itoa::Buffer::new();
        self.put(buf.format(n).as_bytes());
    }

    /// Appends the row's line, newline included, to the chunk.
    fn row(&mut self, r: &Row<'_>) {
        // Room for the longest row of this shape: a float's padded copy is
        // 32 bytes, a flag 2 and a number at most 21 with its comma.
        let floats = 2 + 9 * (r.sensors.len() + r.routers.len()) + usize::from(r.network.is_some());
        let flags = 1 + r.sensors.len() * (1 + usize::from(r.network.is_some()));
        let numbers = 2 + r.team_targets.len();
        let room = self.at + 32 * floats + 2 * flags + 21 * numbers + 1;
        if self.chunk.len() < room {
            self.chunk.resize(room.max(CHUNK_BYTES + room - self.at), 0);
        }
        self.column = 0;
        self.float(r.t);
        for s in r.sensors {
            for x in [s.x, s.y, s.theta, s.v, s.a, s.omega, s.eta_t, s.eta_c, s.eta_o] {
                self.float(x);
            }
            self.flag(s.covered);
            if r.network.is_some() {
                self.flag(s.connected);
            }
        }
        for router in r.routers {
            let (p, v, u) = (router.position, router.velocity, router.input);
            for x in [p.x, p.y, p.z, v.x, v.y, v.z, u.x, u.y, u.z] {
                self.float(x);
            }
        }
        self.flag(r.connected);
        if let Some((components, lambda2)) = r.network {
            self.number(components);
            self.put(b",");
            self.float(lambda2);
        }
        self.float(r.reward);
        self.number(r.target.map_or(0, TargetId::number));
        for g in r.team_targets {
            self.put(b",");
            self.number(g.map_or(0, TargetId::number));
        }
        self.put(b"\n");
    }
}

/// Writes `trajectory.csv`: header first, then one row per frame; floats in
/// the shortest form that round-trips (ryu), flags as 0/1.
#[derive(Debug)]
pub struct CsvRecorder<W: Write> {
    out: W,
    sink: String,
    rows: RowFormatter,
    header_written: bool,
}

impl<W: Write> CsvRecorder<W> {
    /// A recorder writing to `out` (buffer it), named `trajectory.csv` in
    /// errors.
    pub fn new(out: W) -> Self {
        Self { out, sink: TRAJECTORY_FILE.to_string(), rows: RowFormatter::default(), header_written: false }
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.write_pending().and_then(|()| self.out.flush()).map_err(|e| RecordError::new(&self.sink, e))?;
        Ok(self.out)
    }

    /// Writes the rows formatted so far.
    fn write_pending(&mut self) -> io::Result<()> {
        self.out.write_all(self.rows.pending())?;
        self.rows.clear();
        Ok(())
    }

    fn write_header(&mut self, layout: &TrajectoryLayout) -> io::Result<()> {
        self.header_written = true;
        self.write_pending()?;
        writeln!(self.out, "{}", layout.header())
    }

    /// Formats the row; rows are written out a chunk at a time.
    fn write_row(&mut self, r: &Row<'_>) -> io::Result<()> {
        if !self.header_written {
            self.write_header(&r.layout())?;
        }
        self.rows.row(r);
        if self.rows.pending().len() >= CHUNK_BYTES { self.write_pending() } else { Ok(()) }
    }
}

impl<W: Write> Recorder for CsvRecorder<W> {
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        self.write_header(&layout.trajectory).map_err(|e| RecordError::new(&self.sink, e))
    }

    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        Ok(())
    }

    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        self.write_row(&Row::of(f)).map_err(|e| RecordError::new(&self.sink, e))?;
        Ok(Flow::Continue)
    }
}

/// A row's own columns in a [`Batch`], and how many of the batch's
/// sensors, routers and team targets are its.
#[derive(Debug, Clone, Copy)]
struct Head {
    t: f64,
    connected: bool,
    network: Option<(usize, f64)>,
    reward: f64,
    target: Option<TargetId>,
    counts: [usize; 3],
}

/// Rows waiting for the writer thread, in flat vectors.
#[derive(Debug, Default)]
struct Batch {
    /// The header's layout, in the first batch after `begin`.
    header: Option<TrajectoryLayout>,
    heads: Vec<Head>,
    sensors: Vec<SensorFrame>,
    routers: Vec<RouterFrame>,
    team_targets: Vec<Option<TargetId>>,
}

impl Batch {
    /// Empties it, keeping its storage.
    fn clear(&mut self) {
        self.header = None;
        self.heads.clear();
        self.sensors.clear();
        self.routers.clear();
        self.team_targets.clear();
    }

    fn push(&mut self, r: &Row<'_>) {
        let counts = [r.sensors.len(), r.routers.len(), r.team_targets.len()];
        if self.heads.capacity() == 0 {
            // A fresh batch: room for all its rows at once.
            let rows = BATCH_VALUES / (1 + counts[0] + counts[1]) + 1;
            self.heads.reserve(rows);
            self.sensors.reserve(rows * counts[0]);
            self.routers.reserve(rows * counts[1]);
            self.team_targets.reserve(rows * counts[2]);
        }
        let (t, connected, network, reward, target) = (r.t, r.connected, r.network, r.reward, r.target);
        self.heads.push(Head { t, connected, network, reward, target, counts });
        self.sensors.extend_from_slice(r.sensors);
        self.routers.extend_from_slice(r.routers);
        self.team_targets.extend_from_slice(r.team_targets);
    }

    /// How many values it holds (a batch is sent once it holds enough).
    fn size(&self) -> usize {
        self.heads.len() + self.sensors.len() + self.routers.len()
    }

    /// Each row, in order.
    fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        let mut at = [0usize; 3];
        self.heads.iter().map(move |h| {
            let [s, r, g] = at;
            let [ls, lr, lg] = h.counts;
            at = [s + ls, r + lr, g + lg];
            Row {
                t: h.t,
                sensors: &self.sensors[s..s + ls],
                routers: &self.routers[r..r + lr],
                connected: h.connected,
                network: h.network,
                team_targets: &self.team_targets[g..g + lg],
                reward: h.reward,
                target: h.target,
            }
        })
    }
}

/// About how many values (rows, sensors, routers) a batch holds before it
/// goes to the writer: large enough that handing it over costs little per
/// row (about 85 of the paper's rows), small enough that the writer starts
/// early and a swarm's rows do not pile up in memory (at most five batches
/// or their texts are alive: one filling, one queued, one being written,
/// two spares). Smaller is also faster here: every page of a fresh batch or
/// text is a page fault (about 5 us each on a virtual machine), and with
/// 2,048 values the paper run's batches and texts (about 130 and 300 KB)
/// took 250 of its 530 faults; with 512, 280 in all (`perf stat -e
/// page-faults`).
const BATCH_VALUES: usize = 1 << 9;

/// What the simulation's thread hands the writer: rows to format, or rows
/// it formatted itself because the writer was behind. The writer hands
/// each back emptied, for reuse (fresh memory would be paged in anew).
#[derive(Debug)]
enum Parcel {
    Rows(Batch),
    Text(Vec<u8>),
}

/// Writes `trajectory.csv` as [`CsvRecorder`] does, byte for byte, but
/// formats and writes in a thread of its own (spawned in a
/// [`std::thread::scope`]), so that the simulation does not wait for
/// either: rows are copied into batches and handed over. When the writer
/// still has a batch waiting (formatting the paper run's floats takes about
/// as long as simulating it, and the kernel's copy of the file comes on
/// top), the simulation's thread formats the batch itself and hands over
/// its text, so the two threads share the work; the bytes are the same
/// whichever formats a row.
///
/// A write error is reported by the next [`Recorder::frame`] that hands a
/// batch over, or by [`CsvThread::finish`].
#[derive(Debug)]
pub struct CsvThread<'scope> {
    batch: Batch,
    to_writer: Option<SyncSender<Parcel>>,
    emptied: Receiver<Parcel>,
    /// An emptied text to format the next batch into.
    spare_text: Vec<u8>,
    /// Formats the batches the writer was too busy to take.
    rows: RowFormatter,
    /// How many batches this thread formatted.
    #[cfg(test)]
    formatted_here: usize,
    writer: Option<ScopedJoinHandle<'scope, io::Result<()>>>,
}

impl<'scope> CsvThread<'scope> {
    /// Starts the writer thread on `out` (buffer it) in `scope`.
    pub fn spawn<'env, W: Write + Send + 'scope>(scope: &'scope Scope<'scope, 'env>, out: W) -> Self {
        let (to_writer, parcels) = sync_channel(1);
        let (give_back, emptied) = sync_channel(3);
        let writer = scope.spawn(move || write_parcels(out, parcels, give_back));
        CsvThread {
            batch: Batch::default(),
            to_writer: Some(to_writer),
            emptied,
            spare_text: Vec::new(),
            rows: RowFormatter::default(),
            #[cfg(test)]
            formatted_here: 0,
            writer: Some(writer),
        }
    }

    /// Hands the last rows over, waits for the writer to write and flush
    /// them, and reports its error if it had one.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.hand_over()?;
        self.stop()
    }

    /// Takes what the writer has emptied: the next batch to fill (or a
    /// fresh one), keeping an emptied text aside.
    fn next_batch(&mut self) -> Batch {
        let mut batch = None;
        while let Ok(parcel) = self.emptied.try_recv() {
            match parcel {
                Parcel::Rows(b) => batch = Some(b),
                Parcel::Text(t) => self.spare_text = t,
            }
        }
        batch.unwrap_or_default()
    }

    /// Sends the batch, or, when the writer has one queued already, formats
    /// it here and sends its text; a closed channel means the writer
    /// stopped on an error, which it returns.
    fn hand_over(&mut self) -> Result<(), RecordError> {
        let next = self.next_batch();
        let batch = std::mem::replace(&mut self.batch, next);
        let Some(to) = &self.to_writer else { return self.stop() };
        let sent = match to.try_send(Parcel::Rows(batch)) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(Parcel::Rows(mut batch))) => {
                // The first batch always finds the channel empty, so a
                // header here is a `begin` that came after rows.
                if let Some(layout) = &batch.header {
                    self.rows.header(layout);
                }
                for row in batch.rows() {
                    self.rows.row(&row);
                }
                batch.clear();
                self.batch = batch;
                #[cfg(test)]
                {
                    self.formatted_here += 1;
                }
                let text = self.rows.take(std::mem::take(&mut self.spare_text));
                to.send(Parcel::Text(text)).map_err(drop)
            }
            Err(_) => Err(()),
        };
        if sent.is_ok() { Ok(()) } else { self.stop() }
    }

    /// Closes the channel and joins the writer.
    fn stop(&mut self) -> Result<(), RecordError> {
        self.to_writer = None;
        let fail = |e: io::Error| RecordError::new(TRAJECTORY_FILE, e);
        match self.writer.take().map(ScopedJoinHandle::join) {
            Some(Ok(result)) => result.map_err(fail),
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Err(fail(io::Error::other("the trajectory writer has stopped"))),
        }
    }
}

/// How the writer waits for the next parcel: awake for a while (yielding
/// its core), then asleep. A sleeping thread may be woken on the core of
/// the thread that wakes it: on a 2-core virtual machine, `perf sched`
/// showed the writer put on the simulation's core while the other stood
/// idle (an idle virtual core can look busy to the guest's scheduler), the
/// two taking turns on one core for most of the paper run. The time awake
/// halves after each wait that outlasts it (a simulation slower than the
/// writer soon costs no spinning) and is whole again after a wait it
/// covered.
#[derive(Debug)]
struct Waiting {
    awake: std::time::Duration,
}

impl Waiting {
    const AWAKE: std::time::Duration = std::time::Duration::from_millis(1);

    fn next(&mut self, parcels: &Receiver<Parcel>) -> Option<Parcel> {
        let started = std::time::Instant::now();
        loop {
            match parcels.try_recv() {
                Ok(parcel) => {
                    self.awake = Self::AWAKE;
                    return Some(parcel);
                }
                Err(TryRecvError::Disconnected) => return None,
                Err(TryRecvError::Empty) if started.elapsed() < self.awake => std::thread::yield_now(),
                Err(TryRecvError::Empty) => {
                    self.awake /= 2;
                    return parcels.recv().ok();
                }
            }
        }
    }
}

/// The writer thread: each batch's rows formatted and written, or each text
/// written after the rows before it; each parcel handed back emptied; then
/// a flush.
fn write_parcels<W: Write>(out: W, parcels: Receiver<Parcel>, give_back: SyncSender<Parcel>) -> io::Result<()> {
    let mut csv = CsvRecorder::new(out);
    let mut waiting = Waiting { awake: Waiting::AWAKE };
    while let Some(parcel) = waiting.next(&parcels) {
        let emptied = match parcel {
            Parcel::Rows(mut batch) => {
                if let Some(layout) = &batch.header {
                    csv.write_header(layout)?;
                }
                for row in batch.rows() {
                    csv.write_row(&row)?;
                }
                batch.clear();
                Parcel::Rows(batch)
            }
            Parcel::Text(mut text) => {
                // Rows this thread formatted came first; the header went
                // with them.
                csv.header_written = true;
                csv.write_pending()?;
                csv.out.write_all(&text)?;
                text.clear();
                Parcel::Text(text)
            }
        };
        // Nobody waiting for it, or enough spares: dropped.
        let _ = give_back.try_send(emptied);
    }
    csv.write_pending()?;
    csv.out.flush()
}

impl Recorder for CsvThread<'_> {
    fn begin(&mut self, layout: &RunLayout) -> Result<(), RecordError> {
        self.batch.header = Some(layout.trajectory);
        Ok(())
    }

    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        Ok(())
    }

    fn frame(&mut self, f: &Frame<'_>) -> Result<Flow, RecordError> {
        // Without `begin`, the writer's CsvRecorder writes the header from
        // the first row's layout.
        self.batch.push(&Row::of(f));
        if self.batch.size() >= BATCH_VALUES {
            self.hand_over()?;
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn floats_are_written_as_ryu_writes_them() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let specials = [0.0, -0.0, 1e-7, 1e16, 1e15, 1e22, 5e-324, f64::MAX, f64::MIN_POSITIVE, 0.1, 23.65, -1.5e300];
        let random = (0..200_000).map(|i| {
            if i % 2 == 0 {
                f64::from_bits(rng.random::<u64>())
            } else {
                (rng.random::<f64>() - 0.5) * 10f64.powi(rng.random_range(-12..20))
            }
        });
        let mut ryu = ryu::Buffer::new();
        for x in specials.into_iter().chain(random).filter(|x| x.is_finite()) {
            let text = Text::of(x);
            let written = std::str::from_utf8(&text.bytes[..text.len as usize]).unwrap();
            assert_eq!(written, format!("{},", ryu.format_finite(x)), "{x:e}");
        }
    }

    /// A row's text written naively: every float formatted by ryu.
    fn naive(r: &Row<'_>) -> String {
        let mut ryu = ryu::Buffer::new();
        let mut f = |x: f64| format!("{},", ryu.format_finite(x));
        let mut line = f(r.t);
        for s in r.sensors {
            for x in [s.x, s.y, s.theta, s.v, s.a, s.omega, s.eta_t, s.eta_c, s.eta_o] {
                line += &f(x);
            }
            line += if s.covered { "1," } else { "0," };
        }
        for router in r.routers {
            for x in
                router.position.to_array().into_iter().chain(router.velocity.to_array()).chain(router.input.to_array())
            {
                line += &f(x);
            }
        }
        line += if r.connected { "1," } else { "0," };
        line += &f(r.reward);
        line += &r.target.map_or(0, TargetId::number).to_string();
        line + "\n"
    }

    #[test]
    fn remembered_columns_write_what_formatting_afresh_writes() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        // Values that repeat, flip sign (0 and -0 differ), and jump.
        let pool = [0.0, -0.0, 0.1, 1e16, -1e-7, 23.65, f64::MAX, 5e-324];
        let draw = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| {
            if rng.random::<f64>() < 0.6 { pool[rng.random_range(0..pool.len())] } else { rng.random::<f64>() * 1e3 }
        };
        let mut rows = RowFormatter::default();
        // The same rows through a recorder, which writes them a chunk at a
        // time (seven chunks here).
        let mut recorder = CsvRecorder::new(Vec::new());
        let mut expected = String::new();
        for _ in 0..2000 {
            let sensors: Vec<SensorFrame> = (0..2)
                .map(|_| SensorFrame {
                    x: draw(&mut rng),
                    y: draw(&mut rng),
                    theta: draw(&mut rng),
                    eta_o: draw(&mut rng),
                    covered: rng.random::<bool>(),
                    ..Default::default()
                })
                .collect();
            let routers = [RouterFrame {
                position: DVec3::new(draw(&mut rng), 0.0, draw(&mut rng)),
                velocity: DVec3::ZERO,
                input: DVec3::splat(draw(&mut rng)),
            }];
            let row = Row {
                t: draw(&mut rng),
                sensors: &sensors,
                routers: &routers,
                connected: rng.random::<bool>(),
                network: None,
                team_targets: &[],
                reward: draw(&mut rng),
                target: Some(TargetId(rng.random_range(0..3))),
            };
            rows.row(&row);
            assert_eq!(std::str::from_utf8(rows.pending()).unwrap(), naive(&row));
            rows.clear();
            recorder.write_row(&row).unwrap();
            expected += &naive(&row);
        }
        let written = String::from_utf8(recorder.finish().unwrap()).unwrap();
        let (header, body) = written.split_once('\n').unwrap();
        assert!(header.starts_with("t,"), "{header}");
        assert!(body.len() > 4 * CHUNK_BYTES && body == expected, "{} bytes", body.len());
    }

    /// Every row of `scenario`'s run (every `k`-th), through both writers.
    fn both_writers(scenario: &crate::Scenario, k: usize) -> (Vec<u8>, Vec<u8>) {
        let mut direct = Vec::new();
        let mut threaded = Vec::new();
        std::thread::scope(|scope| {
            let mut recorders = (
                super::super::EveryKth::new(CsvRecorder::new(&mut direct), k),
                super::super::EveryKth::new(CsvThread::spawn(scope, &mut threaded), k),
            );
            crate::Simulation::new(scenario).run(&mut recorders).unwrap();
            recorders.0.inner.finish().unwrap();
            recorders.1.inner.finish().unwrap();
        });
        (direct, threaded)
    }

    #[test]
    fn the_writer_thread_writes_the_same_bytes() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
        for (name, k) in [("paper.toml", 1), ("paper.toml", 7), ("relay-chain.toml", 1), ("two-groups.toml", 3)] {
            let scenario = crate::Scenario::load(&dir.join(name)).unwrap();
            let (direct, threaded) = both_writers(&scenario, k);
            assert!(direct.len() > 10_000, "{name}");
            assert!(direct == threaded, "{name} every {k}: the files differ");
        }
    }

    /// A sink whose first write takes 0.3 s (a disk spinning up).
    struct Slow<'a>(&'a mut Vec<u8>);

    impl Write for Slow<'_> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.0.is_empty() {
                std::thread::sleep(std::time::Duration::from_millis(300));
            }
            self.0.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn batches_the_busy_writer_cannot_take_are_formatted_by_the_simulation_in_order() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
        let scenario = crate::Scenario::load(&dir.join("paper.toml")).unwrap();
        let mut direct = Vec::new();
        let mut threaded = Vec::new();
        let formatted_here = std::thread::scope(|scope| {
            let mut recorders = (CsvRecorder::new(&mut direct), CsvThread::spawn(scope, Slow(&mut threaded)));
            crate::Simulation::new(&scenario).run(&mut recorders).unwrap();
            recorders.0.finish().unwrap();
            let formatted_here = recorders.1.formatted_here;
            recorders.1.finish().unwrap();
            formatted_here
        });
        // About 15 batches of 400 rows: while the writer waits for its
        // first write, the simulation (some 20,000 steps/s even in a debug
        // build) fills the next batch, which waits in the channel, and the
        // one after, which it formats itself.
        assert!(formatted_here >= 1, "{formatted_here} batches formatted by the simulation's thread");
        assert!(direct == threaded, "the files differ");
    }

    /// A sink that fails once it has taken `left` bytes.
    struct Failing {
        left: usize,
    }

    impl Write for Failing {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if buf.len() > self.left {
                return Err(io::Error::other("disk full"));
            }
            self.left -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_write_error_stops_the_run_with_its_message() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
        let scenario = crate::Scenario::load(&dir.join("paper.toml")).unwrap();
        // The file is about 3.4 MB. The error reaches the run at the next
        // batch handed over, or at finish when the writer is behind.
        for left in [0, 50_000, 1_000_000, 3_300_000] {
            let error = std::thread::scope(|scope| {
                let mut csv = CsvThread::spawn(scope, Failing { left });
                match crate::Simulation::new(&scenario).run(&mut csv) {
                    Ok(()) => csv.finish().unwrap_err().to_string(),
                    Err(e) => e.to_string(),
                }
            });
            assert!(error.contains("disk full") && error.contains(TRAJECTORY_FILE), "{left}: {error}");
        }
    }

    #[test]
    fn without_begin_both_writers_take_the_header_from_the_first_row() {
        let sensors = [SensorFrame { x: 0.5, covered: true, ..Default::default() }; 2];
        let routers = [RouterFrame { position: DVec3::Z, velocity: DVec3::ZERO, input: DVec3::ZERO }];
        let frame = Frame {
            step: 0,
            t: 0.0,
            sensors: &sensors,
            routers: &routers,
            connected: true,
            reward: 1.0,
            target: None,
            min_clearance: None,
            min_separation: None,
            last: true,
            network: None,
        };
        let mut direct = CsvRecorder::new(Vec::new());
        assert_eq!(direct.frame(&frame).unwrap(), Flow::Continue);
        let direct = direct.finish().unwrap();
        let mut threaded = Vec::new();
        std::thread::scope(|scope| {
            let mut csv = CsvThread::spawn(scope, &mut threaded);
            assert_eq!(csv.frame(&frame).unwrap(), Flow::Continue);
            csv.finish().unwrap();
        });
        assert!(direct.starts_with(TrajectoryLayout::paper(2).header().as_bytes()));
        assert_eq!(direct, threaded);
    }

    #[test]
    fn csv_floats_round_trip() {
        let sensors =
            [SensorFrame { x: 0.1, y: -1e-20, theta: std::f64::consts::PI, covered: true, ..Default::default() }];
        let frame = Frame {
            step: 0,
            t: 0.0,
            sensors: &sensors,
            routers: &[RouterFrame {
                position: DVec3::new(1.0 / 3.0, 0.0, 1.0),
                velocity: DVec3::ZERO,
                input: DVec3::ZERO,
            }],
            connected: true,
            reward: 1.5,
            target: Some(TargetId(0)),
            min_clearance: None,
            min_separation: None,
            last: true,
            network: None,
        };
        let mut rec = CsvRecorder::new(Vec::new());
        assert_eq!(rec.frame(&frame).unwrap(), Flow::Continue);
        let text = String::from_utf8(rec.finish().unwrap()).unwrap();
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(row[1].parse::<f64>().unwrap(), 0.1);
        assert_eq!(row[2].parse::<f64>().unwrap(), -1e-20);
        assert_eq!(row[3].parse::<f64>().unwrap(), std::f64::consts::PI);
        assert_eq!(row[10], "1");
        assert_eq!(row[11].parse::<f64>().unwrap(), 1.0 / 3.0);
        assert_eq!(*row.last().unwrap(), "1");
    }
}
