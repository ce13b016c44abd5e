//! Progress on stderr: indicatif bars when stderr is a terminal, plain periodic log lines
//! otherwise, nothing with `--quiet`. What the lines say is [`pairdrag_campaign::progress`]'s.

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use pairdrag_campaign::campaign::{CampaignProgress, RunState};
use pairdrag_campaign::progress::{run_fraction, run_message, CampaignTally};
use pairdrag_campaign::spec::RunSpec;
use pairdrag_core::{Observer, ObserverError, Sample};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Campaign display: an overall bar and one line per active run on a terminal, plain log
/// lines otherwise (a sample line at most every 30 s).
pub struct CampaignDisplay {
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    state: Mutex<DisplayState>,
    start: Instant,
    quiet: bool,
}

struct DisplayState {
    tally: CampaignTally,
    lines: HashMap<usize, ProgressBar>,
    last_log: Option<Instant>,
}

impl CampaignDisplay {
    pub fn new(runs: &[&RunSpec]) -> Self {
        let quiet = crate::logging::quiet();
        let multi = (!quiet && std::io::stderr().is_terminal()).then(MultiProgress::new);
        let overall = multi.as_ref().map(|m| {
            let b = m.add(ProgressBar::new(runs.len() as u64));
            b.set_style(
                ProgressStyle::with_template(
                    // indicatif's own ETA would count runs, not their cost: the tally's is in msg
                    "{bar:30} {pos}/{len} runs, {msg} [{elapsed_precise}]",
                )
                .expect("template"),
            );
            b
        });
        CampaignDisplay {
            multi,
            overall,
            state: Mutex::new(DisplayState {
                tally: CampaignTally::new(runs),
                lines: HashMap::new(),
                last_log: None,
            }),
            start: Instant::now(),
            quiet,
        }
    }

    /// Clears the overall bar once the campaign has returned.
    pub fn finish(&self) {
        if let Some(o) = &self.overall {
            o.finish_and_clear();
        }
    }

    fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

impl CampaignProgress for CampaignDisplay {
    fn started(&self, spec: &RunSpec) {
        let mut st = self.state.lock().unwrap();
        if let Some(m) = &self.multi {
            let line = m.add(ProgressBar::new_spinner());
            line.set_message(format!("{} starting", spec.id));
            st.lines.insert(spec.index, line);
        } else if !self.quiet {
            eprintln!("[{:>7.1} s] start {}", self.elapsed(), spec.id);
        }
    }

    fn sample(&self, spec: &RunSpec, strain: f64, steps_per_second: f64) {
        let mut st = self.state.lock().unwrap();
        st.tally.sample(spec, strain);
        if let Some(line) = st.lines.get(&spec.index) {
            line.set_message(CampaignTally::run_line(spec, strain, steps_per_second));
            line.tick();
            if let Some(o) = &self.overall {
                o.set_message(st.tally.overall_message(self.elapsed()));
            }
        } else if !self.quiet
            && st
                .last_log
                .is_none_or(|t| t.elapsed() > Duration::from_secs(30))
        {
            st.last_log = Some(Instant::now());
            let line = st
                .tally
                .sample_log_line(self.elapsed(), spec, strain, steps_per_second);
            eprintln!("{line}");
        }
    }

    fn finished(&self, spec: &RunSpec, state: RunState, message: Option<&str>) {
        let mut st = self.state.lock().unwrap();
        st.tally.finish(spec);
        if let Some(line) = st.lines.remove(&spec.index) {
            line.finish_and_clear();
        }
        let text = st.tally.finished_line(self.elapsed(), spec, state, message);
        match (&self.multi, &self.overall) {
            (Some(m), Some(o)) => {
                o.inc(1);
                let _ = m.println(text);
            }
            _ if !self.quiet => eprintln!("{text}"),
            _ => {}
        }
    }
}

/// One run's progress: an indicatif bar on a terminal, a plain line every ~10 s otherwise.
pub struct RunDisplay {
    strain_target: f64,
    bar: Option<ProgressBar>,
    last_line: Instant,
    start: Instant,
    quiet: bool,
}

impl RunDisplay {
    pub fn new(strain_target: f64) -> Self {
        let quiet = crate::logging::quiet();
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} strain {msg} [{elapsed_precise} < {eta_precise}]",
                )
                .expect("template"),
            );
            b
        });
        RunDisplay {
            strain_target,
            bar,
            last_line: Instant::now(),
            start: Instant::now(),
            quiet,
        }
    }

    /// Clears the bar once the run has returned.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Observer for RunDisplay {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        let msg = run_message(s, self.strain_target);
        if let Some(b) = &self.bar {
            b.set_position((run_fraction(s, self.strain_target) * 1000.0) as u64);
            b.set_message(msg);
        } else if !self.quiet && self.last_line.elapsed() > Duration::from_secs(10) {
            eprintln!(
                "[{:>7.1} s] strain {msg}",
                self.start.elapsed().as_secs_f64()
            );
            self.last_line = Instant::now();
        }
        Ok(())
    }
}

/// `analyze`'s progress: runs read and their share of the bytes, with the time left at the
/// rate so far; a bar on a terminal, a line every ~10 s otherwise.
pub struct AnalyzeDisplay {
    bar: Option<ProgressBar>,
    state: Mutex<AnalyzeState>,
    start: Instant,
    quiet: bool,
}

#[derive(Default)]
struct AnalyzeState {
    runs: usize,
    bytes: u64,
    runs_done: usize,
    bytes_done: u64,
    last_line: Option<Instant>,
}

impl AnalyzeDisplay {
    pub fn new() -> Self {
        let quiet = crate::logging::quiet();
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(1);
            b.set_style(
                ProgressStyle::with_template("{bar:40} {msg} [{elapsed_precise} < {eta_precise}]")
                    .expect("template"),
            );
            b
        });
        AnalyzeDisplay {
            bar,
            state: Mutex::new(AnalyzeState::default()),
            start: Instant::now(),
            quiet,
        }
    }

    /// Clears the bar once the analysis has returned.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl pairdrag_report::AnalyzeProgress for AnalyzeDisplay {
    fn started(&self, runs: usize, bytes: u64) {
        let mut st = self.state.lock().unwrap();
        st.runs = runs;
        st.bytes = bytes;
        if let Some(b) = &self.bar {
            b.set_length(bytes.max(1));
            b.set_message(format!("0/{runs} runs read"));
        }
    }

    fn run_done(&self, _id: &str, bytes: u64) {
        let mut st = self.state.lock().unwrap();
        st.runs_done += 1;
        st.bytes_done += bytes;
        let message = format!("{}/{} runs read", st.runs_done, st.runs);
        if let Some(b) = &self.bar {
            b.set_position(st.bytes_done);
            b.set_message(message);
        } else if !self.quiet
            && st
                .last_line
                .is_none_or(|t| t.elapsed() > Duration::from_secs(10))
        {
            st.last_line = Some(Instant::now());
            let elapsed = self.start.elapsed().as_secs_f64();
            let fraction = st.bytes_done as f64 / st.bytes.max(1) as f64;
            let eta = (fraction > 0.0).then(|| elapsed * (1.0 - fraction) / fraction);
            eprintln!(
                "[{elapsed:>7.1} s] {message} ({:.0} % of the data), ETA {}",
                100.0 * fraction,
                pairdrag_campaign::progress::format_eta(eta)
            );
        }
    }

    fn writing(&self) {
        if let Some(b) = &self.bar {
            b.set_message("writing analysis.json, figures and the report");
        } else if !self.quiet {
            eprintln!(
                "[{:>7.1} s] runs read; writing analysis.json, figures and the report",
                self.start.elapsed().as_secs_f64()
            );
        }
    }
}
