//! Which pairs bound the time step of a checkpointed Brownian run, and what other gap and spring
//! rules would allow there: for each of STEPS steps, the docs/model.md §6.4 gap and spring limits
//! of every pair from that step's deterministic velocities, and the Δt of alternative rules,
//! as a mean over the steps relative to today's (≈ the factor in steps per strain unit).
//!   cargo run --release --example dt_census -- RUN_DIR STEPS
//! RUN_DIR holds `run.json` and `checkpoint.bin` (copy it first if its campaign is running).
//! Alternatives (c = the fraction, ḣ the deterministic approach rate, h the gap):
//! * `sep-free`: the gap limit only for approaching pairs (ḣ < 0);
//! * `alpha`: c α/(|α′| |ḣ|), the drag's relative change per step, instead of c h/|ḣ|, with
//!   a crossing guard 0.5 h/|ḣ| for approaching pairs;
//! * `spring×k`: the spring fraction k times today's.
mod common;

use pairdrag_core::vec3::{dot, sub};

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: dt_census RUN_DIR STEPS";
    let dir = std::path::PathBuf::from(args.next().expect(usage));
    let steps: usize = args.next().expect(usage).parse().expect(usage);
    let mut sim = common::restore_run(&dir);
    let names = [
        "today",
        "sep-free",
        "alpha",
        "spring×5",
        "sep-free+spring×5",
        "alpha+spring×5",
        "alpha+spring×10",
    ];
    let mut sums = vec![0.0; names.len()];
    // today's binding limit and whether its pair approaches, counted over the steps
    let mut binding: std::collections::BTreeMap<(&str, &str), usize> = Default::default();
    for _ in 0..steps {
        let before = sim.strain();
        sim.advance(before + 1.0, &mut ()).expect("step");
        let (p, _, ws) = sim.parts_mut();
        let (pairs, u, rate) = (&ws.stage0.pairs, &ws.stage0.u, ws.rate);
        let (cg, cs) = (p.dt.gap_fraction, p.dt.spring_fraction);
        let law = &p.law;
        // per rule: (gap-like limit, spring limit), minimised over pairs
        let mut best = [f64::INFINITY; 7];
        let mut why = ("none", "");
        let mut today_min = f64::INFINITY;
        for q in &pairs.pairs {
            let h = q.h.max(law.min_gap);
            let du = sub(u[q.j as usize], u[q.i as usize]);
            let hdot = dot(du, q.n) + rate * q.r * q.n[0] * q.n[1];
            let eps = 1e-3;
            let a = law.alpha_unshifted(h);
            let slope = ((law.alpha_unshifted(h * (1.0 - eps))
                - law.alpha_unshifted(h * (1.0 + eps)))
                / (2.0 * eps * h))
                .abs();
            let length = if slope > 0.0 {
                a / slope
            } else {
                f64::INFINITY
            };
            let gap = if hdot != 0.0 {
                cg * h / hdot.abs()
            } else {
                f64::INFINITY
            };
            let approaching = hdot < 0.0;
            let sep_free = if approaching { gap } else { f64::INFINITY };
            let alpha = if hdot != 0.0 {
                let a = cg * length / hdot.abs();
                if approaching {
                    a.min(0.5 * h / hdot.abs())
                } else {
                    a
                }
            } else {
                f64::INFINITY
            };
            let k = q.terms.spring.stiffness;
            let spring = if k > 0.0 {
                cs * q.terms.alpha / k
            } else {
                f64::INFINITY
            };
            let rules = [
                gap.min(spring),
                sep_free.min(spring),
                alpha.min(spring),
                gap.min(5.0 * spring),
                sep_free.min(5.0 * spring),
                alpha.min(5.0 * spring),
                alpha.min(10.0 * spring),
            ];
            for (b, r) in best.iter_mut().zip(rules) {
                *b = b.min(r);
            }
            if rules[0] < today_min {
                today_min = rules[0];
                why = (
                    if gap <= spring { "gap" } else { "spring" },
                    if approaching { "in" } else { "out" },
                );
            }
        }
        let strain_limit = p.dt.max_strain / rate;
        for (s, b) in sums.iter_mut().zip(best) {
            *s += b.min(strain_limit) / best[0].min(strain_limit);
        }
        *binding.entry(why).or_default() += 1;
    }
    println!(
        "{}: {steps} steps from strain {:.4}",
        dir.display(),
        sim.strain()
    );
    for (name, s) in names.iter().zip(sums) {
        println!("  {name:<20} mean Δt / today's {:.2}", s / steps as f64);
    }
    println!("  today's binding limit: {binding:?}");
}
