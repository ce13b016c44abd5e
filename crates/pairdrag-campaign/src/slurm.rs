//! The Slurm job-array script of a campaign (`pairdrag slurm`).

use crate::select::RunSelection;
use crate::spec::{Campaign, Shard};
use std::path::Path;

/// The sbatch script for a campaign as a job array of `tasks` shards.
///
/// Array element K runs shard K/`tasks` of the runs `only` selects, with the same `--only` terms
/// (each single-quoted for the shell), so the tasks split the selection between them.
#[allow(clippy::too_many_arguments)]
pub fn slurm_script(
    campaign: &Campaign,
    campaign_file: &Path,
    out_root: &Path,
    tasks: usize,
    jobs: usize,
    threads_per_run: usize,
    only: &RunSelection,
    binary: &Path,
) -> String {
    let cpus = jobs * threads_per_run;
    let logs = out_root.join(campaign.name()).join("slurm");
    let selected = only.runs_of_shard(campaign, Shard::ALL).len();
    let (what, rule, only_flags) = if only.is_all() {
        (
            format!("{} runs", campaign.len()),
            "runs with index",
            String::new(),
        )
    } else {
        let quote = |t: String| format!("'{}'", t.replace('\'', "'\\''"));
        let flags: Vec<String> = only
            .terms()
            .iter()
            .map(|t| format!(" --only {}", quote(t.to_string())))
            .collect();
        let flags = flags.concat();
        (
            format!(
                "{selected} of its {} runs, selected by{flags}",
                campaign.len()
            ),
            "selected runs at positions",
            flags,
        )
    };
    format!(
        "#!/bin/bash\n\
         # Campaign '{name}' ({what}) as a Slurm job array: element K runs shard K/{tasks}\n\
         # (the {rule} p with p mod {tasks} == K). Resubmitting resumes:\n\
         # finished runs are skipped, interrupted ones continue from their checkpoints.\n\
         # Written by `pairdrag slurm`.\n\
         #SBATCH --job-name=pairdrag-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={logs}/shard-%a.out\n\
         set -euo pipefail\n\
         mkdir -p {logs}\n\
         exec {bin} campaign {file} --out {out} --shard \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\" \\\n    \
         --jobs {jobs} --threads-per-run {threads_per_run}{only_flags}\n",
        name = campaign.name(),
        last = tasks.saturating_sub(1),
        logs = logs.display(),
        bin = binary.display(),
        file = campaign_file.display(),
        out = out_root.display(),
    )
}
