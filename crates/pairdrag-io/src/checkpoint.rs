//! `checkpoint.bin`: the state that lets a run continue bit-identically (docs/outputs.md).
//!
//! Layout, all little-endian: magic `PDCKPT08` (older files still load: `PDCKPT07` lacks the
//! final Lees–Edwards offset at strain 0, which is 0 there; `PDCKPT06` has the layout of 7
//! but its Brownian run drew Box–Muller deviates, see [`Checkpoint::box_muller_noise`];
//! `PDCKPT05` has no one-body Δt count, `PDCKPT04` no
//! measurement block, `PDCKPT03` neither and its factor block counts CG iterations per step,
//! `PDCKPT02` has no factor block either, and `PDCKPT01` not even radii); the resolved run config as JSON (u64 length +
//! bytes), to refuse a checkpoint of a different config; the number of complete output
//! segments (u32), of bond rows written (u64) and the wall seconds so far (f64); the simulation [`Snapshot`] (box lengths,
//! N, positions, radii, solver warm start, strain, time, step, run counters, sampling schedule); the
//! summary accumulator's series (count, then length + values each); the stale-factor
//! preconditioner's state (positions it was built at, its strain, steps since and the sum of
//! their CG iterations per solve, refresh due as 0/1); the measurement block, which never
//! affects results: the run's time split so far (8 f64, [`StageTimes`] in field order), its
//! Δt-limit counts (8 u64: gap, spring, brownian, strain, boundary, halved, rate_floor,
//! one_body) and the strain they count from
//! (f64); the Lees–Edwards offset at strain 0 ([`Snapshot::initial_offset`], f64); finally an FNV-1a 64
//! checksum of everything before it, so a truncated or damaged file is detected. Floats are
//! stored as their bit patterns: restoring is exact.

use std::path::Path;

use pairdrag_core::{DtLimitCounts, FactorState, RunStats, Snapshot, StageTimes};

use crate::error::IoError;
use crate::json::write_bytes_atomic;

pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 8] = b"PDCKPT08";
/// The layout before the offset at strain 0 (`system.start_from`): every run started at 0.
const MAGIC_V7: &[u8; 8] = b"PDCKPT07";
/// The layout of 7, written while the Brownian deviates were Box–Muller's (before 2026-12-24),
/// and by a run begun then ([`Checkpoint::box_muller_noise`]).
const MAGIC_V6: &[u8; 8] = b"PDCKPT06";
/// The layout before the one-body Δt count.
const MAGIC_V5: &[u8; 8] = b"PDCKPT05";
/// The layout before the measurement block.
const MAGIC_V4: &[u8; 8] = b"PDCKPT04";
/// The factor block's iteration count as a u64 sum of iterations per step (commit 6f1ffef).
const MAGIC_V3: &[u8; 8] = b"PDCKPT03";
/// The layout before the factor block.
const MAGIC_V2: &[u8; 8] = b"PDCKPT02";
/// The layout before radii were stored (all radii 1/2).
const MAGIC_V1: &[u8; 8] = b"PDCKPT01";

/// What a checkpoint holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub config_json: String,
    pub segments: u32,
    pub bond_rows: u64,
    /// Wall-clock seconds spent on the run before this checkpoint.
    pub wall_seconds: f64,
    pub snapshot: Snapshot,
    pub summary_series: Vec<Vec<f64>>,
    /// Wall seconds by stage and Δt-limit counts of the run so far (summary.json's
    /// `time_split` and `dt_limits`), counted from strain `measured_from_strain`: 0, or the
    /// strain of a `PDCKPT04` or older checkpoint the run was resumed from, which held none.
    pub stage_times: StageTimes,
    pub dt_limits: DtLimitCounts,
    pub measured_from_strain: f64,
    /// The run drew Box–Muller deviates before some checkpoint (it was written by `PDCKPT06`
    /// or older code, before the ziggurat): resumed, a Brownian run goes on with other
    /// deviates, statistically the same but not bit-identical to an uninterrupted run of
    /// either version. Kept once set: such a run's later checkpoints are written under the
    /// `PDCKPT06` magic (the same layout), so every later resume still knows it.
    pub box_muller_noise: bool,
}

use crate::file_sums::fnv1a64;

struct Enc(Vec<u8>);

impl Enc {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.f64(*x));
    }
    fn v3s(&mut self, v: &[[f64; 3]]) {
        self.u64(v.len() as u64);
        v.iter().flatten().for_each(|x| self.f64(*x));
    }
}

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

impl Dec<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.b.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    fn len(&mut self) -> Option<usize> {
        let n = self.u64()? as usize;
        // a length can never exceed the bytes left
        (n <= self.b.len()).then_some(n)
    }
    fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.len()?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn v3s(&mut self) -> Option<Vec<[f64; 3]>> {
        let n = self.len()?;
        (0..n)
            .map(|_| Some([self.f64()?, self.f64()?, self.f64()?]))
            .collect()
    }
}

pub fn encode_checkpoint(c: &Checkpoint) -> Vec<u8> {
    let mut e = Enc(if c.box_muller_noise { MAGIC_V6 } else { MAGIC }.to_vec());
    e.u64(c.config_json.len() as u64);
    e.0.extend_from_slice(c.config_json.as_bytes());
    e.u64(c.segments as u64);
    e.u64(c.bond_rows);
    e.f64(c.wall_seconds);
    let s = &c.snapshot;
    s.lengths.iter().for_each(|l| e.f64(*l));
    e.v3s(&s.positions);
    e.f64s(&s.radii);
    e.v3s(&s.u_prev);
    e.f64(s.strain);
    e.f64(s.time);
    e.u64(s.step);
    let st = &s.stats;
    for v in [st.steps, st.rejected_steps, st.solves, st.cg_iterations] {
        e.u64(v);
    }
    e.f64(st.strain);
    e.u64(st.samples);
    e.f64(s.next_sample);
    e.f64(s.next_frame);
    e.u64(s.iterations_since_sample);
    e.u64(s.solves_since_sample);
    e.u64(c.summary_series.len() as u64);
    c.summary_series.iter().for_each(|v| e.f64s(v));
    let f = &s.factor;
    e.v3s(&f.positions);
    e.f64(f.strain);
    e.u64(f.steps);
    e.f64(f.iterations_per_solve);
    e.u64(f.due as u64);
    // destructured, so that a new field cannot be left out of the file unnoticed
    let StageTimes {
        neighbours,
        pairs,
        brownian,
        time_step,
        solve,
        integrate,
        stress,
        output,
    } = c.stage_times;
    for v in [
        neighbours, pairs, brownian, time_step, solve, integrate, stress, output,
    ] {
        e.f64(v);
    }
    let DtLimitCounts {
        gap,
        spring,
        brownian,
        strain,
        boundary,
        halved,
        rate_floor,
        one_body,
    } = c.dt_limits;
    for v in [
        gap, spring, brownian, strain, boundary, halved, rate_floor, one_body,
    ] {
        e.u64(v);
    }
    e.f64(c.measured_from_strain);
    if !c.box_muller_noise {
        e.f64(s.initial_offset);
    }
    let sum = fnv1a64(&e.0);
    e.u64(sum);
    e.0
}

pub fn decode_checkpoint(bytes: &[u8]) -> Option<Checkpoint> {
    let (body, tail) = bytes.split_at_checked(bytes.len().checked_sub(8)?)?;
    let v1 = body.starts_with(MAGIC_V1);
    let v2 = body.starts_with(MAGIC_V2);
    let v3 = body.starts_with(MAGIC_V3);
    let v4 = body.starts_with(MAGIC_V4);
    let v5 = body.starts_with(MAGIC_V5);
    let v6 = body.starts_with(MAGIC_V6);
    let v7 = body.starts_with(MAGIC_V7);
    if !(body.starts_with(MAGIC) || v1 || v2 || v3 || v4 || v5 || v6 || v7)
        || u64::from_le_bytes(tail.try_into().ok()?) != fnv1a64(body)
    {
        return None;
    }
    let mut d = Dec { b: body, at: 8 };
    let n = d.len()?;
    let config_json = String::from_utf8(d.take(n)?.to_vec()).ok()?;
    let segments = u32::try_from(d.u64()?).ok()?;
    let bond_rows = d.u64()?;
    let wall_seconds = d.f64()?;
    let lengths = [d.f64()?, d.f64()?, d.f64()?];
    let positions = d.v3s()?;
    let radii = if v1 { Vec::new() } else { d.f64s()? };
    let u_prev = d.v3s()?;
    let strain = d.f64()?;
    let time = d.f64()?;
    let step = d.u64()?;
    let stats = RunStats {
        steps: d.u64()?,
        rejected_steps: d.u64()?,
        solves: d.u64()?,
        cg_iterations: d.u64()?,
        strain: d.f64()?,
        samples: d.u64()?,
    };
    let snapshot = Snapshot {
        lengths,
        initial_offset: 0.0,
        positions,
        radii,
        u_prev,
        strain,
        time,
        step,
        stats,
        next_sample: d.f64()?,
        next_frame: d.f64()?,
        iterations_since_sample: d.u64()?,
        solves_since_sample: d.u64()?,
        factor: FactorState::default(),
    };
    let mut snapshot = snapshot;
    let k = d.len()?;
    let summary_series = (0..k).map(|_| d.f64s()).collect::<Option<Vec<_>>>()?;
    if !(v1 || v2) {
        snapshot.factor = FactorState {
            positions: d.v3s()?,
            strain: d.f64()?,
            steps: d.u64()?,
            // version 3 counted per step, with two solves in a plain step
            iterations_per_solve: if v3 { d.u64()? as f64 / 2.0 } else { d.f64()? },
            due: match d.u64()? {
                0 => false,
                1 => true,
                _ => return None,
            },
        };
    }
    let (stage_times, dt_limits, measured_from_strain) = if v1 || v2 || v3 || v4 {
        // no totals: they start here
        (StageTimes::default(), DtLimitCounts::default(), strain)
    } else {
        let stage_times = StageTimes {
            neighbours: d.f64()?,
            pairs: d.f64()?,
            brownian: d.f64()?,
            time_step: d.f64()?,
            solve: d.f64()?,
            integrate: d.f64()?,
            stress: d.f64()?,
            output: d.f64()?,
        };
        let dt_limits = DtLimitCounts {
            gap: d.u64()?,
            spring: d.u64()?,
            brownian: d.u64()?,
            strain: d.u64()?,
            boundary: d.u64()?,
            halved: d.u64()?,
            rate_floor: d.u64()?,
            one_body: if v5 { 0 } else { d.u64()? },
        };
        (stage_times, dt_limits, d.f64()?)
    };
    if !(v1 || v2 || v3 || v4 || v5 || v6 || v7) {
        snapshot.initial_offset = d.f64()?;
    }
    (d.at == body.len()).then_some(Checkpoint {
        config_json,
        segments,
        bond_rows,
        wall_seconds,
        snapshot,
        summary_series,
        stage_times,
        dt_limits,
        measured_from_strain,
        box_muller_noise: v1 || v2 || v3 || v4 || v5 || v6,
    })
}

/// Writes `checkpoint.bin` atomically (temporary name, fsync, rename).
pub fn write_checkpoint(dir: &Path, c: &Checkpoint) -> Result<(), IoError> {
    write_bytes_atomic(&dir.join(CHECKPOINT_FILE), &encode_checkpoint(c))
}

/// Reads `checkpoint.bin`: `Ok(None)` when there is none, an error when it is damaged.
pub fn read_checkpoint(dir: &Path) -> Result<Option<Checkpoint>, IoError> {
    let path = dir.join(CHECKPOINT_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).map_err(|e| IoError::io(&path, e))?;
    decode_checkpoint(&bytes)
        .map(Some)
        .ok_or_else(|| IoError::invalid(&path, "damaged or truncated checkpoint"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint {
            config_json: "{\"a\":1}".into(),
            segments: 3,
            bond_rows: 123_456,
            wall_seconds: 12.5,
            snapshot: Snapshot {
                lengths: [5.0, 5.5, 6.0],
                initial_offset: 0.0,
                positions: vec![[0.1, 0.2, 0.3], [1.0 / 3.0, -0.0, 4.0]],
                radii: vec![0.5, 0.7],
                u_prev: vec![[1e-300, f64::MIN_POSITIVE, -2.5], [0.0; 3]],
                strain: 0.37,
                time: 0.00037,
                step: 991,
                stats: RunStats {
                    steps: 991,
                    rejected_steps: 2,
                    solves: 2000,
                    cg_iterations: 1_234_567,
                    strain: 0.37,
                    samples: 38,
                },
                next_sample: 0.38,
                next_frame: 0.5,
                iterations_since_sample: 17,
                solves_since_sample: 2,
                factor: FactorState {
                    positions: vec![[0.3, 0.2, 0.1], [2.0, 1.0 / 7.0, 3.0]],
                    strain: 0.25,
                    steps: 12,
                    iterations_per_solve: 37.5,
                    due: true,
                },
            },
            summary_series: vec![vec![1.5, 2.5], vec![], vec![f64::NAN]],
            stage_times: StageTimes {
                neighbours: 0.5,
                pairs: 1.25,
                brownian: 0.125,
                time_step: 0.0625,
                solve: 10.0 / 3.0,
                integrate: 0.25,
                stress: 0.03125,
                output: 2.0,
            },
            dt_limits: DtLimitCounts {
                gap: 900,
                spring: 50,
                brownian: 3,
                strain: 1,
                boundary: 37,
                halved: 2,
                rate_floor: 0,
                one_body: 4,
            },
            measured_from_strain: 0.125,
            box_muller_noise: false,
        }
    }

    /// A `PDCKPT06` file has today's layout and loads with everything as written, marked as
    /// a run of the Box–Muller noise, and is written back the same; a current file is not.
    #[test]
    fn version_6_checkpoints_load_marked_as_box_muller_noise() {
        let c = sample();
        assert!(
            !decode_checkpoint(&encode_checkpoint(&c))
                .unwrap()
                .box_muller_noise
        );
        let mut bytes = version_7_bytes(&c);
        reseal(&mut bytes, MAGIC_V6);
        let back = decode_checkpoint(&bytes).expect("a version-6 file loads");
        assert!(back.box_muller_noise);
        // re-encoded it keeps its magic: a later resume still knows the run's first part
        assert_eq!(encode_checkpoint(&back), bytes);
    }

    /// The measurement block's bytes: 8 f64, 8 u64 and an f64.
    const MEASURED_BYTES: usize = 8 * 8 + 8 * 8 + 8;

    /// Replaces the magic of `bytes` and its checksum.
    fn reseal(bytes: &mut [u8], magic: &[u8; 8]) {
        bytes[..8].copy_from_slice(magic);
        let body = bytes.len() - 8;
        let sum = fnv1a64(&bytes[..body]);
        bytes[body..].copy_from_slice(&sum.to_le_bytes());
    }

    /// The bytes of `c` (whose offset at strain 0 is 0) without that offset, as `PDCKPT07`
    /// wrote them.
    fn version_7_bytes(c: &Checkpoint) -> Vec<u8> {
        assert_eq!(c.snapshot.initial_offset, 0.0);
        let mut bytes = encode_checkpoint(c);
        let body = bytes.len() - 8;
        bytes.drain(body - 8..body);
        reseal(&mut bytes, MAGIC_V7);
        bytes
    }

    /// A `PDCKPT07` file (before `system.start_from`) loads with offset 0 at strain 0 and
    /// everything else as written; a current file keeps its offset.
    #[test]
    fn version_7_checkpoints_load_with_no_offset_at_strain_0() {
        let c = sample();
        let back = decode_checkpoint(&version_7_bytes(&c)).expect("a version-7 file loads");
        assert_eq!(back.snapshot, c.snapshot);
        assert!(!back.box_muller_noise);
        let mut moved = c.clone();
        moved.snapshot.initial_offset = 1.0 / 3.0;
        let back = decode_checkpoint(&encode_checkpoint(&moved)).unwrap();
        assert_eq!(
            back.snapshot.initial_offset.to_bits(),
            (1.0f64 / 3.0).to_bits()
        );
    }

    /// The bytes of `c` without the measurement block, as `PDCKPT04` wrote them.
    fn version_4_bytes(c: &Checkpoint) -> Vec<u8> {
        let mut bytes = version_7_bytes(c);
        let body = bytes.len() - 8;
        bytes.drain(body - MEASURED_BYTES..body);
        reseal(&mut bytes, MAGIC_V4);
        bytes
    }

    /// A `PDCKPT05` file (before the one-body count: 7 counts) loads with one_body = 0 and
    /// everything else as written.
    #[test]
    fn version_5_checkpoints_load_without_the_one_body_count() {
        let c = sample();
        let mut bytes = version_7_bytes(&c);
        let body = bytes.len() - 8;
        // one_body is the last u64 before the f64 of measured_from_strain
        bytes.drain(body - 16..body - 8);
        reseal(&mut bytes, MAGIC_V5);
        let back = decode_checkpoint(&bytes).expect("a version-5 file loads");
        let mut want = c.clone();
        want.dt_limits.one_body = 0;
        // written before the ziggurat
        want.box_muller_noise = true;
        // compared as bytes: the sample's series hold a NaN, which `==` never matches
        assert_eq!(encode_checkpoint(&back), encode_checkpoint(&want));
        assert_eq!(back.dt_limits, want.dt_limits);
    }

    /// A `PDCKPT04` file (written before the measurement block) loads with no totals, counted
    /// from its own strain.
    #[test]
    fn version_4_checkpoints_load_with_measurements_from_their_strain() {
        let c = sample();
        let back = decode_checkpoint(&version_4_bytes(&c)).expect("a version-4 file loads");
        assert_eq!(back.snapshot, c.snapshot);
        assert_eq!(back.summary_series[0], vec![1.5, 2.5]);
        assert_eq!(back.stage_times, StageTimes::default());
        assert_eq!(back.dt_limits, DtLimitCounts::default());
        assert_eq!(back.measured_from_strain, 0.37);
    }

    /// The bytes of `c` without the factor block, as `PDCKPT02` wrote them.
    fn version_2_bytes(c: &Checkpoint) -> Vec<u8> {
        let mut bytes = version_4_bytes(c);
        let block = 8 + 24 * c.snapshot.factor.positions.len() + 4 * 8;
        let body = bytes.len() - 8;
        bytes.drain(body - block..body);
        reseal(&mut bytes, MAGIC_V2);
        bytes
    }

    /// A `PDCKPT03` file (iterations per step as a u64) loads with them halved: two solves in
    /// a plain step.
    #[test]
    fn version_3_checkpoints_load_with_iterations_per_solve() {
        let c = sample();
        let mut bytes = version_4_bytes(&c);
        // the f64 after the factor's positions, strain and steps, before `due` and the sum
        let at = bytes.len() - 8 - 8 - 8;
        assert_eq!(bytes[at..at + 8], 37.5f64.to_bits().to_le_bytes());
        bytes[at..at + 8].copy_from_slice(&75u64.to_le_bytes());
        reseal(&mut bytes, MAGIC_V3);
        let back = decode_checkpoint(&bytes).expect("a version-3 file loads");
        assert_eq!(back.snapshot, c.snapshot);
    }

    /// A `PDCKPT02` file (written before the stale factor) loads with no factor: the
    /// restored run builds one at its first step.
    #[test]
    fn version_2_checkpoints_load_without_a_factor() {
        let c = sample();
        let back = decode_checkpoint(&version_2_bytes(&c)).expect("a version-2 file loads");
        assert_eq!(back.snapshot.factor, FactorState::default());
        let mut expected = c.snapshot.clone();
        expected.factor = FactorState::default();
        assert_eq!(back.snapshot, expected);
        assert_eq!(back.summary_series[0], vec![1.5, 2.5]);
    }

    /// A `PDCKPT01` file (written before radii were stored) loads with empty radii, which
    /// the simulation reads as all 1/2.
    #[test]
    fn version_1_checkpoints_still_load() {
        let mut c = sample();
        c.snapshot.radii.clear();
        let mut bytes = version_2_bytes(&c);
        // drop the (empty) radii block: its u64 length follows the positions
        let at = 8 + 8 + c.config_json.len() + 8 + 8 + 8 + 3 * 8 + 8 + 2 * 3 * 8;
        assert_eq!(bytes[at..at + 8], 0u64.to_le_bytes());
        bytes.drain(at..at + 8);
        reseal(&mut bytes, MAGIC_V1);
        let back = decode_checkpoint(&bytes).expect("a version-1 file loads");
        c.snapshot.factor = FactorState::default();
        assert_eq!(back.snapshot, c.snapshot);
    }

    #[test]
    fn round_trip_is_exact() {
        let mut c = sample();
        c.snapshot.initial_offset = 2.75;
        let back = decode_checkpoint(&encode_checkpoint(&c)).unwrap();
        assert_eq!(back.snapshot, c.snapshot);
        assert_eq!(back.config_json, c.config_json);
        assert_eq!((back.segments, back.bond_rows), (3, 123_456));
        assert_eq!(back.summary_series[0], vec![1.5, 2.5]);
        assert!(back.summary_series[2][0].is_nan());
        assert_eq!(back.snapshot.positions[1][1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.snapshot.radii, vec![0.5, 0.7]);
        assert_eq!(back.stage_times, c.stage_times);
        assert_eq!(back.dt_limits, c.dt_limits);
        assert_eq!(back.measured_from_strain, 0.125);
    }

    #[test]
    fn damage_is_detected() {
        let bytes = encode_checkpoint(&sample());
        assert!(decode_checkpoint(&bytes[..bytes.len() - 1]).is_none());
        let mut flipped = bytes.clone();
        flipped[40] ^= 1;
        assert!(decode_checkpoint(&flipped).is_none());
        assert!(decode_checkpoint(&[]).is_none());
        let dir = tempfile::tempdir().unwrap();
        assert!(read_checkpoint(dir.path()).unwrap().is_none());
        std::fs::write(dir.path().join(CHECKPOINT_FILE), &bytes[..20]).unwrap();
        let e = read_checkpoint(dir.path()).unwrap_err();
        assert!(e.to_string().contains("checkpoint.bin"), "{e}");
    }
}
