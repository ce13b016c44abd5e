//! One run folder → its analysis: streams `bonds.parquet` and `frames.parquet` sample by sample
//! (merge-joined on `sample`), feeds the pure functions of `pairdrag-analysis`, and keeps only
//! accumulators (histograms, per-sample scalars, maps), so memory is bounded by one sample.

use std::path::Path;

use pairdrag_analysis::clusters::{clusters, Cluster, GyrationAccumulator};
use pairdrag_analysis::criterion::median_contact_gap;
use pairdrag_analysis::deformation::{affine_fit, unwrap_displacements};
use pairdrag_analysis::fit::Histogram;
use pairdrag_analysis::network::{contact_stats, percolation, Edge};
use pairdrag_analysis::partial::PartialStress;
use pairdrag_analysis::particle_stress::{most_stressed, particle_stresses, StressHistory};
use pairdrag_analysis::radii::{all_equal, centre_distances, sphere_volume};
use pairdrag_analysis::structure::{
    flow_gradient_wavevectors, string_order_parameter, structure_factor_in_box, SqMap,
};
use pairdrag_analysis::voronoi::tessellate;
use pairdrag_core::laws::PairLaw;
use pairdrag_core::{Bond, LeesEdwardsBox};
use pairdrag_io::{SampleBonds, SampleFrame};
use serde::Deserialize;

use crate::{AnalyzeError, AnalyzeOptions};

mod histograms;
mod meta;

pub use histograms::{
    class_index, force_bin_width, force_thresholds, histogram_pe, merge_histograms,
    partial_subsets, ForceHistograms, Thresholds, MAX_FORCE_BINS,
};
pub use meta::{mean_shear_rate, read_meta, RunMeta};

/// Bin width of the local volume fraction φ_i = (4/3)π a_i³/V_i histograms (docs/model.md §8.8).
pub const PHI_BIN: f64 = 0.0025;

/// Everything accumulated over a run's production window.
pub struct RunAccumulator {
    pub meta: RunMeta,
    opts: AnalyzeOptions,
    /// Rows read from bonds.parquet (whole file, warm-up included).
    pub bond_rows: u64,
    pub samples: u64,
    /// Pair-term bonds (every pair inside the drag cutoff), every production sample.
    pub forces: ForceHistograms,
    /// Voronoi neighbours carrying a pair term, on production samples with a frame.
    pub voronoi_forces: ForceHistograms,
    pub contact_fraction: Vec<f64>,
    pub contact_coordination: Vec<f64>,
    pub voronoi_contact_fraction: Vec<f64>,
    pub voronoi_contact_coordination: Vec<f64>,
    /// Voronoi neighbours per particle, and the fractions linking Voronoi and pair-term bonds.
    pub voronoi_coordination: Vec<f64>,
    pub voronoi_pairs_with_pair_term: Vec<f64>,
    pub pair_terms_that_are_voronoi: Vec<f64>,
    pub percolates: Vec<f64>,
    pub percolation_dimension: Vec<f64>,
    pub largest_contact_cluster: Vec<f64>,
    /// Per sample: the median gap h* of the contact bonds and the criterion Pe·τ_c(h*) with
    /// τ_c = α_c/k of the run's law for equal spheres (docs/model.md §3.3; samples without contact
    /// bonds are skipped).
    pub contact_gap_median: Vec<f64>,
    pub gamma_tau_c: Vec<f64>,
    law: PairLaw,
    pub partial: Vec<PartialStress>,
    /// |f_lub| thresholds from the run's force quantiles (see [`Thresholds`]).
    pub thresholds: Thresholds,
    /// Cluster graphs (contact, gap, force quantiles) with their gyration accumulators
    /// (clusters that do not wrap the box) and, per sample, the fraction of particles in
    /// clusters that wrap it.
    pub graphs: Vec<GraphAcc>,
    /// (M, affine ratio, rotation / (Δγ/2)) over one frame interval, of contact clusters [0]
    /// and of high-force clusters [1].
    pub deformation: [Vec<(usize, f64, f64)>; 2],
    pub deformation_window: Vec<f64>,
    pub history: Option<StressHistory>,
    pub history_start: f64,
    pub local_phi: Histogram,
    pub local_phi_high: Histogram,
    /// Exact sums for the means: [all, high-force] × (Σ φᵢ, Σ 1/φᵢ).
    pub local_phi_sums: [(f64, f64); 2],
    /// (Σ sphere volumes, Σ cell volumes) over all cells: their ratio is the box φ when the
    /// cells tile the box (reported for unequal radii, where 1/⟨1/φᵢ⟩ is not the box φ).
    pub local_phi_volumes: (f64, f64),
    pub sq: SqMap,
    pub sq_high: SqMap,
    pub string_order: Vec<f64>,
    pub frames: u64,
    pending: Option<PendingClusters>,
}

/// Contact clusters fixed at one frame, followed to the next frame (docs/model.md §8.5).
struct PendingClusters {
    strain: f64,
    bx: LeesEdwardsBox,
    positions: Vec<[f64; 3]>,
    clusters: [Vec<Cluster>; 2],
}

/// Which bonds are the edges of a cluster graph (docs/model.md §8.4).
#[derive(Clone, Debug, serde::Serialize, Deserialize)]
pub enum Graph {
    /// Coats in contact, h < 2δ.
    Contact,
    /// h below this gap (d).
    GapBelow(f64),
    /// |f_lub| above `threshold` kT/d, the run's `quantile` of |f_lub|.
    ForceAbove { quantile: f64, threshold: f64 },
}

impl Graph {
    pub fn name(&self) -> String {
        match self {
            Graph::Contact => "contact".into(),
            Graph::GapBelow(h) => format!("gap_below_{h}"),
            Graph::ForceAbove { quantile, .. } => format!("force_above_q{quantile}"),
        }
    }

    fn has(&self, b: &Bond) -> bool {
        match *self {
            Graph::Contact => b.in_contact,
            Graph::GapBelow(h) => b.gap < h,
            Graph::ForceAbove { threshold, .. } => b.f_lub.abs() > threshold,
        }
    }
}

#[derive(Clone, Debug, serde::Serialize, Deserialize)]
pub struct GraphAcc {
    pub graph: Graph,
    pub gyration: GyrationAccumulator,
    pub wrapping_fraction: Vec<f64>,
}

impl RunAccumulator {
    pub fn new(
        meta: RunMeta,
        thresholds: Thresholds,
        opts: &AnalyzeOptions,
    ) -> Result<Self, AnalyzeError> {
        let width = thresholds.bin_width;
        let hist = |w| Histogram::new(w).map_err(AnalyzeError::analysis);
        let sq = || SqMap::new(meta.lengths, opts.q_max).map_err(AnalyzeError::analysis);
        let partial = partial_subsets(opts.high_force)
            .into_iter()
            .map(|(s, p)| {
                PartialStress::new(s, p)
                    .and_then(|acc| acc.with_radii(&meta.radii))
                    .map_err(AnalyzeError::analysis)
            })
            .collect::<Result<_, _>>()?;
        let history_start =
            (meta.config.run.strain - opts.history_window).max(meta.config.run.warmup_strain);
        let model = (meta.config.model_for_pairs())
            .map_err(|e| AnalyzeError::input(&meta.folder, e.to_string()))?;
        let law = PairLaw::from_model(&model);
        Ok(RunAccumulator {
            forces: ForceHistograms::new(width)?,
            voronoi_forces: ForceHistograms::new(width)?,
            local_phi: hist(PHI_BIN)?,
            local_phi_high: hist(PHI_BIN)?,
            local_phi_sums: [(0.0, 0.0); 2],
            local_phi_volumes: (0.0, 0.0),
            sq: sq()?,
            sq_high: sq()?,
            partial,
            opts: opts.clone(),
            meta,
            bond_rows: 0,
            samples: 0,
            contact_fraction: Vec::new(),
            contact_coordination: Vec::new(),
            voronoi_contact_fraction: Vec::new(),
            voronoi_contact_coordination: Vec::new(),
            voronoi_coordination: Vec::new(),
            voronoi_pairs_with_pair_term: Vec::new(),
            pair_terms_that_are_voronoi: Vec::new(),
            percolates: Vec::new(),
            percolation_dimension: Vec::new(),
            largest_contact_cluster: Vec::new(),
            contact_gap_median: Vec::new(),
            gamma_tau_c: Vec::new(),
            law,
            graphs: std::iter::once(Graph::Contact)
                .chain(std::iter::once(Graph::GapBelow(opts.gap_threshold)))
                .chain(thresholds.quantiles.iter().zip(&thresholds.clusters).map(
                    |(&quantile, &threshold)| Graph::ForceAbove {
                        quantile,
                        threshold,
                    },
                ))
                .map(|graph| GraphAcc {
                    graph,
                    gyration: GyrationAccumulator::new(),
                    wrapping_fraction: Vec::new(),
                })
                .collect(),
            thresholds,
            deformation: [Vec::new(), Vec::new()],
            deformation_window: Vec::new(),
            history: None,
            history_start,
            string_order: Vec::new(),
            frames: 0,
            pending: None,
        })
    }

    fn in_production(&self, strain: f64) -> bool {
        strain >= self.meta.config.run.warmup_strain
    }

    /// One sample: its bonds and, when the sample carries one, its frame.
    pub fn add(
        &mut self,
        s: &SampleBonds,
        frame: Option<&SampleFrame>,
    ) -> Result<(), AnalyzeError> {
        self.bond_rows += s.bonds.len() as u64;
        if !self.in_production(s.strain) {
            return Ok(());
        }
        self.samples += 1;
        let n = self.meta.n;
        let at = |what: &str, e: String| {
            AnalyzeError::analysis(format!("sample {} ({what}): {e}", s.sample))
        };
        let bx = match frame {
            Some(f) => LeesEdwardsBox {
                lengths: self.meta.lengths,
                offset: f.frame.lees_edwards_offset,
            },
            None => {
                LeesEdwardsBox::sheared_from(self.meta.lengths, self.meta.initial_offset, s.strain)
            }
        };

        for b in &s.bonds {
            self.forces.add(b);
        }
        let stats = contact_stats(&s.bonds, n).map_err(|e| at("contacts", e.to_string()))?;
        self.contact_fraction.push(stats.contact_fraction);
        self.contact_coordination.push(stats.contact_coordination);
        if let Some(h) = median_contact_gap(s.bonds.iter().map(|b| (b.gap, b.in_contact))) {
            self.contact_gap_median.push(h);
            let tau_c = self.law.relaxation_time(h);
            if tau_c.is_finite() {
                self.gamma_tau_c.push(self.meta.pe * tau_c);
            }
        }

        // Bond vectors n (a_i + a_j + h), image-resolved (bit-identical to n (1 + h) for radii ½).
        let distances = centre_distances(&s.bonds, Some(&self.meta.radii))
            .map_err(|e| at("bond vectors", e.to_string()))?;
        let edges_of = |keep: &dyn Fn(&Bond) -> bool| -> Vec<Edge> {
            s.bonds
                .iter()
                .zip(&distances)
                .filter(|(b, _)| keep(b))
                .map(|(b, &r)| Edge::from_bond_with_distance(b, r))
                .collect()
        };
        let contact_edges = edges_of(&|b| b.in_contact);
        let perc =
            percolation(&bx, n, &contact_edges).map_err(|e| at("percolation", e.to_string()))?;
        self.percolates
            .push(if perc.percolates { 1.0 } else { 0.0 });
        self.percolation_dimension.push(perc.dimension as f64);
        self.largest_contact_cluster
            .push(perc.largest_cluster as f64 / n as f64);

        for p in &mut self.partial {
            p.add_sample(&s.bonds)
                .map_err(|e| at("partial stress", e.to_string()))?;
        }

        // Cluster graphs: gyration of the clusters that do not wrap the box (docs/model.md §8.4).
        // The contact clusters and those of the `high_force_quantile` graph are also followed
        // for the deformation tensor on frames.
        let mut contact_clusters = Vec::new();
        let mut force_clusters = Vec::new();
        for g in &mut self.graphs {
            let edges = edges_of(&|b| g.graph.has(b));
            let cs = clusters(&bx, n, &edges, 2).map_err(|e| at("clusters", e.to_string()))?;
            let mut wrapping = 0;
            for c in &cs {
                if c.wraps {
                    wrapping += c.members.len();
                } else {
                    g.gyration
                        .add(c)
                        .map_err(|e| at("gyration", e.to_string()))?;
                }
            }
            g.wrapping_fraction.push(wrapping as f64 / n as f64);
            match g.graph {
                Graph::Contact => contact_clusters = cs,
                Graph::ForceAbove { quantile, .. } if quantile == self.opts.high_force_quantile => {
                    force_clusters = cs
                }
                _ => {}
            }
        }

        if s.strain >= self.history_start {
            let stresses = particle_stresses(n, &s.bonds, Some(&self.meta.radii))
                .map_err(|e| at("particle stress", e.to_string()))?;
            if self.history.is_none() {
                let tracked = most_stressed(&stresses, self.opts.tracked_particles)
                    .map_err(|e| at("particle stress", e.to_string()))?;
                self.history = Some(StressHistory::new(tracked));
            }
            if let Some(h) = &mut self.history {
                h.record(s.strain, &stresses)
                    .map_err(|e| at("stress history", e.to_string()))?;
            }
        }

        if let Some(f) = frame {
            self.add_frame(s, f, &bx, [&contact_clusters, &force_clusters])?;
        }
        Ok(())
    }

    fn add_frame(
        &mut self,
        s: &SampleBonds,
        f: &SampleFrame,
        bx: &LeesEdwardsBox,
        graphs: [&[Cluster]; 2],
    ) -> Result<(), AnalyzeError> {
        let n = self.meta.n;
        let at = |what: &str, e: String| {
            AnalyzeError::analysis(format!("frame of sample {} ({what}): {e}", s.sample))
        };
        let positions = &f.frame.positions;
        if positions.len() != n {
            return Err(at(
                "frame",
                format!("{} positions for {n} particles", positions.len()),
            ));
        }
        if f.frame.radii != self.meta.radii {
            return Err(at(
                "frame",
                "radii differ from those of the run's first frame".into(),
            ));
        }
        self.frames += 1;

        // Voronoi neighbours and cell volumes (docs/model.md §8.1, §8.8): the radical (power)
        // tessellation when the radii differ, the Voronoi one (the same cells) when they are
        // equal.
        let radii = &self.meta.radii;
        let weights = (!all_equal(radii)).then_some(&radii[..]);
        let tess = tessellate(bx, positions, weights, self.opts.min_face_area)
            .map_err(|e| at("Voronoi", e.to_string()))?;
        let pairs = tess.neighbour_pairs();
        let is_voronoi = |b: &Bond| pairs.binary_search(&(b.i.min(b.j), b.i.max(b.j))).is_ok();
        let voronoi_bonds: Vec<Bond> = s.bonds.iter().filter(|b| is_voronoi(b)).copied().collect();
        for b in &voronoi_bonds {
            self.voronoi_forces.add(b);
        }
        let stats = contact_stats(&voronoi_bonds, n).map_err(|e| at("contacts", e.to_string()))?;
        self.voronoi_contact_fraction.push(stats.contact_fraction);
        self.voronoi_contact_coordination
            .push(stats.contact_coordination);
        self.voronoi_coordination
            .push(2.0 * pairs.len() as f64 / n as f64);
        let fraction = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        self.voronoi_pairs_with_pair_term
            .push(fraction(voronoi_bonds.len(), pairs.len()));
        self.pair_terms_that_are_voronoi
            .push(fraction(voronoi_bonds.len(), s.bonds.len()));

        // High-force particles: the `high_force_particle_fraction` of particles with the largest
        // maximum bond |f_lub| in this frame (ties broken by index).
        let mut largest = vec![0.0f64; n];
        for b in &s.bonds {
            let f = b.f_lub.abs();
            for k in [b.i as usize, b.j as usize] {
                largest[k] = largest[k].max(f);
            }
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| largest[b].total_cmp(&largest[a]).then(a.cmp(&b)));
        let selected = (self.opts.high_force_particle_fraction * n as f64).ceil() as usize;
        let mut high = vec![false; n];
        for &k in order.iter().take(selected.min(n)) {
            high[k] = largest[k] > 0.0;
        }
        // φᵢ = (4/3)π aᵢ³ / Vᵢ (= (π/6)/Vᵢ for unit diameters, bit for bit)
        for ((cell, &h), &a) in tess.cells.iter().zip(&high).zip(radii) {
            let sphere = sphere_volume(a);
            let phi = sphere / cell.volume;
            self.local_phi_volumes.0 += sphere;
            self.local_phi_volumes.1 += cell.volume;
            self.local_phi.add(phi);
            self.local_phi_sums[0].0 += phi;
            self.local_phi_sums[0].1 += 1.0 / phi;
            if h {
                self.local_phi_high.add(phi);
                self.local_phi_sums[1].0 += phi;
                self.local_phi_sums[1].1 += 1.0 / phi;
            }
        }

        // S(q) in the flow–gradient plane, all and high-force particles (docs/model.md §8.7).
        let qs = flow_gradient_wavevectors(bx, self.opts.q_max)
            .map_err(|e| at("S(q)", e.to_string()))?;
        let sq =
            structure_factor_in_box(bx, positions, &qs).map_err(|e| at("S(q)", e.to_string()))?;
        self.sq
            .add(&qs, &sq)
            .map_err(|e| at("S(q)", e.to_string()))?;
        let high_positions: Vec<[f64; 3]> = positions
            .iter()
            .zip(&high)
            .filter(|(_, &h)| h)
            .map(|(p, _)| *p)
            .collect();
        if high_positions.len() >= 2 {
            let sq = structure_factor_in_box(bx, &high_positions, &qs)
                .map_err(|e| at("S(q)", e.to_string()))?;
            self.sq_high
                .add(&qs, &sq)
                .map_err(|e| at("S(q)", e.to_string()))?;
        }
        self.string_order.push(
            string_order_parameter(bx, positions, self.opts.q_ring)
                .map_err(|e| at("string order", e.to_string()))?,
        );

        // Effective deformation of the clusters fixed at the previous frame (docs/model.md §8.5).
        if let Some(p) = self.pending.take() {
            let window = s.strain - p.strain;
            if window > 0.0 && window <= self.opts.deformation_window_max {
                for (g, c) in p
                    .clusters
                    .iter()
                    .enumerate()
                    .flat_map(|(g, cs)| cs.iter().map(move |c| (g, c)))
                {
                    let disp = unwrap_displacements(
                        &p.bx,
                        bx,
                        &p.positions,
                        positions,
                        &c.members,
                        &c.unwrapped,
                    )
                    .map_err(|e| at("deformation", e.to_string()))?;
                    if let Some(d) = affine_fit(&c.unwrapped, &disp, window)
                        .map_err(|e| at("deformation", e.to_string()))?
                    {
                        self.deformation[g].push((
                            c.members.len(),
                            d.affine_ratio,
                            d.rotation_xy / (0.5 * window),
                        ));
                    }
                }
                self.deformation_window.push(window);
            }
        }
        // Clusters that wrap the box have no consistent unwrapping: follow the others.
        let followed = graphs.map(|cs| {
            cs.iter()
                .filter(|c| c.members.len() >= 4 && !c.wraps)
                .cloned()
                .collect::<Vec<_>>()
        });
        self.pending = Some(PendingClusters {
            strain: s.strain,
            bx: *bx,
            positions: positions.clone(),
            clusters: followed,
        });
        Ok(())
    }
}

/// Streams one run folder through a [`RunAccumulator`].
pub fn analyze_run(folder: &Path, opts: &AnalyzeOptions) -> Result<RunAccumulator, AnalyzeError> {
    let meta = read_meta(folder)?;
    if meta.config.equilibrium() {
        // every estimator here is per Pe or per strain (force bins, σ/Pe, strain windows)
        return Err(AnalyzeError::input(
            &folder.join("run.json"),
            "an equilibrium run (flow.pe = 0): analyze measures sheared runs; the equilibrium \
             stress is in summary.json (stress_*, brownian_stress_*, docs/outputs.md)"
                .to_string(),
        ));
    }
    let bonds_path = folder.join(pairdrag_io::BONDS_FILE);
    if !bonds_path.exists() {
        return Err(AnalyzeError::input(
            &bonds_path,
            "no bonds.parquet (was [output] bonds = false?)".to_string(),
        ));
    }
    let thresholds = force_thresholds(&bonds_path, &meta, opts).map_err(|e| e.in_run(folder))?;
    let mut acc = RunAccumulator::new(meta, thresholds, opts)?;
    let frames_path = folder.join(pairdrag_io::FRAMES_FILE);
    let mut frames = if frames_path.exists() {
        Some(
            pairdrag_io::read_frames(&frames_path)
                .map_err(|e| AnalyzeError::input(&frames_path, e.to_string()))?
                .peekable(),
        )
    } else {
        None
    };
    let bonds = pairdrag_io::read_bond_samples(&bonds_path)
        .map_err(|e| AnalyzeError::input(&bonds_path, e.to_string()))?;
    for s in bonds {
        let s = s.map_err(|e| AnalyzeError::input(&bonds_path, e.to_string()))?;
        // Frames are a subset of the samples, both in sample order: skip frames without bonds.
        let mut frame = None;
        if let Some(it) = frames.as_mut() {
            while let Some(f) = it.next_if(|f| f.as_ref().map_or(true, |f| f.sample <= s.sample)) {
                let f = f.map_err(|e| AnalyzeError::input(&frames_path, e.to_string()))?;
                if f.sample == s.sample {
                    frame = Some(f);
                }
            }
        }
        acc.add(&s, frame.as_ref()).map_err(|e| e.in_run(folder))?;
    }
    Ok(acc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_analysis::partial::{BondSubset, Split};
    use pairdrag_core::RunConfig;
    use std::path::PathBuf;

    #[test]
    fn bin_width_follows_pe_and_caps_the_bin_count() {
        assert_eq!(force_bin_width(100.0, 1e3), 1.0);
        assert_eq!(force_bin_width(1000.0, 1e5), 10.0);
        assert_eq!(force_bin_width(0.1, 1.0), 0.01);
        // 1e7 kT/d at Pe = 1000 would need 1e6 bins of 10: doubled twice to 40 (250 000 bins).
        assert_eq!(force_bin_width(1000.0, 1e7), 40.0);
    }

    #[test]
    fn stress_control_bins_follow_a_power_of_two_pe() {
        let meta = |pe: f64, shear_stress: Option<f64>| RunMeta {
            folder: PathBuf::new(),
            config: RunConfig::default(),
            n: 2,
            phi: 0.5,
            pe,
            shear_stress,
            lengths: [5.0; 3],
            initial_offset: 0.0,
            radii: vec![0.5; 2],
        };
        // rate control: the Pe itself
        assert_eq!(histogram_pe(&meta(1234.5, None)), 1234.5);
        // stress control: 100 · 2^round(log2(Pe/100))
        assert_eq!(histogram_pe(&meta(1028.2, Some(50.0))), 800.0);
        assert_eq!(histogram_pe(&meta(1645.1, Some(50.0))), 1600.0);
        assert_eq!(histogram_pe(&meta(100.0, Some(50.0))), 100.0);
        assert_eq!(histogram_pe(&meta(3.0, Some(0.1))), 100.0 / 32.0);
        // so replicas' widths are powers of two apart and merge
        let w = |pe| force_bin_width(histogram_pe(&meta(pe, Some(1.0))), 1e3);
        assert_eq!((w(1028.2), w(1645.1)), (8.0, 16.0));
        // at low realised rates too: the 0.01 kT/d floor never applies (2⁻⁶ kT/d at most fine)
        assert_eq!((w(0.9), w(1.2)), (1.0 / 64.0, 1.0 / 64.0));
        assert_eq!(w(0.2), 1.0 / 64.0);
        // widths that are not powers of two apart are refused, not mislabelled
        let mut a = Histogram::new(0.01).unwrap();
        a.add(0.005);
        let b = Histogram::new(0.015625).unwrap();
        assert!(merge_histograms(&mut a, &b).is_err());
    }

    #[test]
    fn histograms_of_different_widths_merge_at_the_coarser() {
        let mut a = Histogram::new(1.0).unwrap();
        let mut b = Histogram::new(4.0).unwrap();
        for x in [0.5, 1.5, 2.5, 3.5, 4.5, 9.0] {
            a.add(x);
        }
        b.add(1.0);
        b.add(5.0);
        merge_histograms(&mut a, &b).unwrap();
        assert_eq!(a.width, 4.0);
        // a coarsened: [0,4): 4, [4,8): 1, [8,12): 1; plus b's 1 and 1
        assert_eq!(a.counts, [5, 2, 1]);
        let mut c = Histogram::new(1.0).unwrap();
        c.add(6.5);
        let mut d = Histogram::new(2.0).unwrap();
        d.add(0.5);
        merge_histograms(&mut d, &c).unwrap();
        assert_eq!((d.width, d.counts.clone()), (2.0, vec![1, 0, 0, 1]));
    }

    #[test]
    fn table1_subsets_cover_contact_and_force_with_both_splits() {
        let subsets = partial_subsets(2000.0);
        assert_eq!(subsets.len(), 4);
        assert!(matches!(
            subsets[0],
            (BondSubset::Contact, Split::LubricationClass)
        ));
        assert!(
            matches!(subsets[3], (BondSubset::ForceAbove(f), Split::NetForceSign) if f == 2000.0)
        );
    }
}
