//! `pairdrag export`: a run's frames as a trajectory that OVITO, VMD and ASE open — extended
//! XYZ or a LAMMPS text dump (docs/outputs.md, "Trajectories").
//!
//! **Box.** At an offset Δ the Lees–Edwards images of a particle sit at
//! r + n₁a₁ + n₂a₂ + n₃a₃ with a₁ = (L_x, 0, 0), a₂ = (Δ, L_y, 0), a₃ = (0, 0, L_z): the
//! triclinic cell with tilt xy = Δ. Δ and Δ − k L_x give the same lattice, so the tilt written is
//! Δ reduced to [−L_x/2, L_x/2), the form LAMMPS accepts. Positions are written as
//! frames.parquet stores them (wrapped into the rectangular cell [0, L)), which the periodic
//! lattice places correctly.
//!
//! **Per-particle columns.** Id (0-based in XYZ, 1-based in LAMMPS), a type by size (1 for
//! the smallest radius, 2 for the next, …), radius (d), the non-affine velocity (d/τ_a), and
//! where the run wrote bonds.parquet: the contact number (bonds with
//! `in_contact`; 0 at a sample without rows) and the particle stress S_i = −Σ_j r f_total n nᵀ in kT (the virial of
//! docs/model.md §8.6, compression negative; Σ_i S_i = 2Vσ over the bonds).
//!
//! The file is written under a temporary name and renamed when complete, so a reader never
//! sees half a trajectory.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use pairdrag_analysis::particle_stress::particle_stresses;
use pairdrag_analysis::Sym3;
use pairdrag_core::observe::{Bond, Frame};
use pairdrag_io::{SampleBonds, BONDS_FILE, FRAMES_FILE, STRESS_FILE};
use serde::Deserialize;

use crate::AnalyzeError;

/// The two trajectory formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// Extended XYZ: `Lattice` with the tilt, `Properties` naming the columns.
    Xyz,
    /// LAMMPS text dump, `ITEM: BOX BOUNDS xy xz yz pp pp pp`.
    Lammps,
}

impl TrajectoryFormat {
    /// The default file name in the run folder.
    pub fn default_file_name(self) -> &'static str {
        match self {
            TrajectoryFormat::Xyz => "trajectory.xyz",
            TrajectoryFormat::Lammps => "trajectory.lammpstrj",
        }
    }
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportSummary {
    pub path: PathBuf,
    pub frames: usize,
    /// Frames that carry contact numbers and particle stresses (their sample has bonds).
    pub frames_with_bonds: usize,
}

/// The geometry of one exported frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameHeader {
    pub sample: u64,
    pub strain: f64,
    /// τ_a; from stress.parquet, absent without it.
    pub time: Option<f64>,
    pub lengths: [f64; 3],
    /// Tilt xy = Lees–Edwards offset reduced to [−L_x/2, L_x/2).
    pub tilt: f64,
}

/// The Lees–Edwards offset as the tilt of an equivalent triclinic cell, in [−L_x/2, L_x/2).
pub fn reduced_tilt(offset: f64, lx: f64) -> f64 {
    let t = offset - lx * (offset / lx).round();
    // round() takes halves away from zero, so Δ = −L_x/2 lands on +L_x/2: fold it back
    if t >= 0.5 * lx {
        t - lx
    } else {
        t
    }
}

/// Contact number and particle stress of every particle at one sample.
pub struct BondColumns {
    pub contacts: Vec<u32>,
    pub stresses: Vec<Sym3>,
}

impl BondColumns {
    /// `bonds` of one sample of the file `source` (named in the error of a bad bond).
    pub fn new(
        n: usize,
        bonds: &[Bond],
        radii: &[f64],
        source: &Path,
    ) -> Result<BondColumns, AnalyzeError> {
        let mut contacts = vec![0u32; n];
        for b in bonds.iter().filter(|b| b.in_contact) {
            for p in [b.i, b.j] {
                if let Some(c) = contacts.get_mut(p as usize) {
                    *c += 1;
                }
            }
        }
        let stresses = particle_stresses(n, bonds, Some(radii))
            .map_err(|e| AnalyzeError::input(source, e.to_string()))?;
        Ok(BondColumns { contacts, stresses })
    }
}

/// Type of each particle: 1 for the smallest radius, 2 for the next distinct one, ….
pub fn size_types(radii: &[f64]) -> Vec<u32> {
    let mut distinct: Vec<f64> = radii.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    radii
        .iter()
        .map(|r| distinct.partition_point(|d| d < r) as u32 + 1)
        .collect()
}

/// Particle `k`'s contact number and six stress components, after a space each (nothing
/// without bonds): the same trailing columns in both formats.
fn write_bond_columns(
    w: &mut impl Write,
    bonds: Option<&BondColumns>,
    k: usize,
) -> std::io::Result<()> {
    if let Some(b) = bonds {
        write!(w, " {}", b.contacts[k])?;
        for c in b.stresses[k].0 {
            write!(w, " {c}")?;
        }
    }
    Ok(())
}

/// One extended-XYZ block. Floats are written in Rust's shortest round-trip form, so a reader
/// gets back exactly the stored numbers.
pub fn write_xyz_frame(
    w: &mut impl Write,
    header: &FrameHeader,
    frame: &Frame,
    bonds: Option<&BondColumns>,
) -> std::io::Result<()> {
    let [lx, ly, lz] = header.lengths;
    let mut properties = "species:S:1:pos:R:3:type:I:1:radius:R:1:velo:R:3".to_string();
    if bonds.is_some() {
        properties.push_str(":contacts:I:1:particle_stress:R:6");
    }
    writeln!(w, "{}", frame.positions.len())?;
    write!(
        w,
        "Lattice=\"{lx} 0 0 {} {ly} 0 0 0 {lz}\" Properties={properties} pbc=\"T T T\" \
         Sample={} Strain={}",
        header.tilt, header.sample, header.strain
    )?;
    if let Some(t) = header.time {
        write!(w, " Time={t}")?;
    }
    writeln!(w)?;
    let types = size_types(&frame.radii);
    for (k, p) in frame.positions.iter().enumerate() {
        let v = frame.velocities[k];
        // "X" is the dummy element of ASE and OVITO: a name every reader accepts
        write!(
            w,
            "X {} {} {} {} {} {} {} {}",
            p[0], p[1], p[2], types[k], frame.radii[k], v[0], v[1], v[2]
        )?;
        write_bond_columns(w, bonds, k)?;
        writeln!(w)?;
    }
    Ok(())
}

/// One LAMMPS dump block (TIMESTEP = the sample index). Bounds follow the triclinic dump
/// convention with the origin at 0: x from min(0, xy) to L_x + max(0, xy).
pub fn write_lammps_frame(
    w: &mut impl Write,
    header: &FrameHeader,
    frame: &Frame,
    bonds: Option<&BondColumns>,
) -> std::io::Result<()> {
    let [lx, ly, lz] = header.lengths;
    let xy = header.tilt;
    writeln!(w, "ITEM: TIMESTEP\n{}", header.sample)?;
    writeln!(w, "ITEM: NUMBER OF ATOMS\n{}", frame.positions.len())?;
    writeln!(w, "ITEM: BOX BOUNDS xy xz yz pp pp pp")?;
    writeln!(w, "{} {} {xy}", xy.min(0.0), lx + xy.max(0.0))?;
    writeln!(w, "0 {ly} 0")?;
    writeln!(w, "0 {lz} 0")?;
    let mut columns = "id type x y z radius vx vy vz".to_string();
    if bonds.is_some() {
        columns.push_str(" contacts sxx syy szz sxy sxz syz");
    }
    writeln!(w, "ITEM: ATOMS {columns}")?;
    let types = size_types(&frame.radii);
    for (k, p) in frame.positions.iter().enumerate() {
        let v = frame.velocities[k];
        write!(
            w,
            "{} {} {} {} {} {} {} {} {}",
            k + 1,
            types[k],
            p[0],
            p[1],
            p[2],
            frame.radii[k],
            v[0],
            v[1],
            v[2]
        )?;
        write_bond_columns(w, bonds, k)?;
        writeln!(w)?;
    }
    Ok(())
}

#[derive(Deserialize)]
struct RunRecord {
    n: usize,
    box_lengths: [f64; 3],
}

/// Writes every `every`-th frame of the run in `dir` (frames 0, K, 2K, …) to `out` (default
/// `dir/trajectory.xyz` or `.lammpstrj`).
pub fn export_run(
    dir: &Path,
    format: TrajectoryFormat,
    every: usize,
    out: Option<&Path>,
) -> Result<ExportSummary, AnalyzeError> {
    if every == 0 {
        return Err(AnalyzeError::input(
            dir,
            "--every must be at least 1".to_string(),
        ));
    }
    let record: RunRecord = pairdrag_io::read_json(&dir.join("run.json"))?;
    let frames_path = dir.join(FRAMES_FILE);
    if !frames_path.exists() {
        return Err(no_frames(&frames_path));
    }
    let times = sample_times(&dir.join(STRESS_FILE))?;
    let bonds_path = dir.join(BONDS_FILE);
    let mut bonds = if bonds_path.exists() {
        Some(pairdrag_io::read_bond_samples(&bonds_path)?.peekable())
    } else {
        None
    };

    let path = out.map_or_else(|| dir.join(format.default_file_name()), Path::to_path_buf);
    let tmp = pairdrag_io::tmp_path(&path);
    let io_err = |e: std::io::Error| AnalyzeError::input(&path, e.to_string());
    let mut w = BufWriter::new(File::create(&tmp).map_err(io_err)?);
    let mut summary = ExportSummary {
        path: path.clone(),
        frames: 0,
        frames_with_bonds: 0,
    };
    let written = (|| {
        for (k, f) in pairdrag_io::read_frames(&frames_path)?.enumerate() {
            let f = f?;
            if f.frame.positions.len() != record.n {
                return Err(AnalyzeError::input(
                    &frames_path,
                    format!(
                        "sample {} has {} particles, run.json says {}",
                        f.sample,
                        f.frame.positions.len(),
                        record.n
                    ),
                ));
            }
            let at_sample = match bonds.as_mut() {
                Some(stream) => Some(bonds_of_sample(stream, f.sample)?),
                None => None,
            };
            if k % every != 0 {
                continue;
            }
            let columns = at_sample
                .map(|b| BondColumns::new(record.n, &b, &f.frame.radii, &bonds_path))
                .transpose()?;
            let header = FrameHeader {
                sample: f.sample,
                strain: f.strain,
                time: times.get(&f.sample).copied(),
                lengths: record.box_lengths,
                tilt: reduced_tilt(f.frame.lees_edwards_offset, record.box_lengths[0]),
            };
            match format {
                TrajectoryFormat::Xyz => {
                    write_xyz_frame(&mut w, &header, &f.frame, columns.as_ref())
                }
                TrajectoryFormat::Lammps => {
                    write_lammps_frame(&mut w, &header, &f.frame, columns.as_ref())
                }
            }
            .map_err(io_err)?;
            summary.frames += 1;
            summary.frames_with_bonds += usize::from(columns.is_some());
        }
        if summary.frames == 0 {
            return Err(no_frames(&frames_path));
        }
        w.flush().map_err(io_err)?;
        w.get_ref().sync_all().map_err(io_err)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Err(e) = std::fs::rename(&tmp, &path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(e));
    }
    Ok(summary)
}

fn no_frames(path: &Path) -> AnalyzeError {
    AnalyzeError::input(
        path,
        "no frames to export (the run wrote none: [run] frames_every = 0 or \
         [output] frames = false, or a reduced run folder)"
            .to_string(),
    )
}

/// The bonds of `sample`, skipping earlier samples of the (sample-ordered) stream. Every
/// sample has its bonds in the file, so one without rows had none: an empty list.
fn bonds_of_sample(
    stream: &mut std::iter::Peekable<pairdrag_io::SampleStream<SampleBonds>>,
    sample: u64,
) -> Result<Vec<Bond>, AnalyzeError> {
    loop {
        match stream.peek() {
            Some(Err(_)) => return Err(stream.next().unwrap().unwrap_err().into()),
            Some(Ok(b)) if b.sample < sample => {
                stream.next();
            }
            Some(Ok(b)) if b.sample == sample => {
                return Ok(stream
                    .next()
                    .transpose()?
                    .map_or_else(Vec::new, |b| b.bonds));
            }
            _ => return Ok(Vec::new()),
        }
    }
}

/// sample → time from stress.parquet; empty when the run wrote no stress table.
fn sample_times(path: &Path) -> Result<HashMap<u64, f64>, AnalyzeError> {
    if !path.exists() {
        return Ok(HashMap::new());
    }
    Ok(pairdrag_io::read_stress(path)?
        .into_iter()
        .map(|r| (r.sample, r.time))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> Frame {
        Frame {
            lees_edwards_offset: 7.25,
            positions: vec![[0.5, 1.0, 1.5], [2.25, 3.0, 0.125]],
            velocities: vec![[0.1, -0.2, 0.3], [-1e-7, 0.0, 2.5]],
            radii: vec![0.7, 0.5],
        }
    }

    fn header() -> FrameHeader {
        FrameHeader {
            sample: 12,
            strain: 0.375,
            time: Some(0.00375),
            lengths: [4.0, 5.0, 6.0],
            tilt: reduced_tilt(7.25, 4.0),
        }
    }

    #[test]
    fn the_tilt_is_the_offset_reduced_to_half_a_box() {
        assert_eq!(reduced_tilt(7.25, 4.0), -0.75);
        assert_eq!(reduced_tilt(1.5, 4.0), 1.5);
        assert_eq!(reduced_tilt(-1.5, 4.0), -1.5);
        assert_eq!(reduced_tilt(2.0, 4.0), -2.0);
        assert_eq!(reduced_tilt(-2.0, 4.0), -2.0);
        assert_eq!(reduced_tilt(-6.5, 4.0), 1.5);
    }

    #[test]
    fn types_number_the_sizes_from_the_smallest() {
        assert_eq!(size_types(&[0.7, 0.5, 0.5, 0.7]), [2, 1, 1, 2]);
        assert_eq!(size_types(&[0.5; 3]), [1, 1, 1]);
    }

    #[test]
    fn an_xyz_block_carries_the_lattice_and_exact_numbers() {
        let mut out = Vec::new();
        write_xyz_frame(&mut out, &header(), &frame(), None).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "2");
        assert_eq!(
            lines[1],
            "Lattice=\"4 0 0 -0.75 5 0 0 0 6\" \
             Properties=species:S:1:pos:R:3:type:I:1:radius:R:1:velo:R:3 pbc=\"T T T\" \
             Sample=12 Strain=0.375 Time=0.00375"
        );
        assert_eq!(lines[2], "X 0.5 1 1.5 2 0.7 0.1 -0.2 0.3");
        assert_eq!(lines[3], "X 2.25 3 0.125 1 0.5 -0.0000001 0 2.5");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn a_lammps_block_has_the_triclinic_bounds() {
        let bond = Bond {
            i: 0,
            j: 1,
            gap: 0.05,
            n: [1.0, 0.0, 0.0],
            f_lub: 3.0,
            f_spring: 1.0,
            in_contact: true,
            class: pairdrag_core::observe::BondClass::Compression,
            sxy: 0.0,
            n1: 0.0,
        };
        let columns = BondColumns::new(2, &[bond], &frame().radii, Path::new("b")).unwrap();
        let mut out = Vec::new();
        write_lammps_frame(&mut out, &header(), &frame(), Some(&columns)).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            &lines[..9],
            [
                "ITEM: TIMESTEP",
                "12",
                "ITEM: NUMBER OF ATOMS",
                "2",
                "ITEM: BOX BOUNDS xy xz yz pp pp pp",
                "-0.75 4 -0.75",
                "0 5 0",
                "0 6 0",
                "ITEM: ATOMS id type x y z radius vx vy vz contacts sxx syy szz sxy sxz syz",
            ]
        );
        // r = 0.7 + 0.5 + 0.05 = 1.25, f_total = 4: S_xx = −r f = −5 on both particles
        assert_eq!(lines[9], "1 2 0.5 1 1.5 0.7 0.1 -0.2 0.3 1 -5 0 0 0 0 0");
        assert_eq!(
            lines[10],
            "2 1 2.25 3 0.125 0.5 -0.0000001 0 2.5 1 -5 0 0 0 0 0"
        );
    }
}
