use super::status::parse_rows;
use super::*;

#[test]
fn squeue_and_sacct_rows_give_each_task_its_state() {
    let rows = "12|1|COMPLETED|None\n12|2|CANCELLED by 0|None\n13|1|RUNNING|None\n12|4|PENDING|Resources\n";
    let got = parse_rows(rows, "12");
    assert_eq!(got.len(), 3);
    assert_eq!(got[&2], ("CANCELLED".into(), "None".into()));
    assert_eq!(got[&4], ("PENDING".into(), "Resources".into()));
}

#[test]
fn the_job_script_runs_the_shard_of_its_task_with_the_campaign_s_flags() {
    let m = Manifest {
        name: "final".into(),
        scenario: "/shared/it's here/final.toml".into(),
        runs: 40,
        seed: 7,
        tasks: 4,
        run_args: vec!["--localiser".into(), "particles".into()],
        pico: "/shared/bin/pico".into(),
        config_dir: "/shared/config".into(),
        build: "b".into(),
        out: "/shared/out.jsonl".into(),
        submissions: Vec::new(),
    };
    let opts = SlurmOptions {
        partition: Some("short".into()),
        cpus_per_task: 2,
        extra: vec!["--qos=low".into()],
        ..SlurmOptions::default()
    };
    let s = job_script(&m, Path::new("/shared/out.jsonl.slurm"), &opts);
    assert!(s.starts_with("#!/bin/sh\n"), "{s}");
    for want in [
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --qos=low\n",
        "#SBATCH --output=/shared/out.jsonl.slurm/slurm-%A_%a.out\n",
        "'/shared/it'\\''s here/final.toml' --runs 40 --seed 7 --shard \"$task/4\"",
        "--out '/shared/out.jsonl.slurm'\"/shard-$task.jsonl\" --resume '--localiser' 'particles'\n",
    ] {
        assert!(s.contains(want), "{want} not in\n{s}");
    }
    assert!(!s.contains("--time"), "{s}");
}

#[test]
fn tasks_default_to_a_few_minutes_of_runs_each() {
    assert_eq!(default_tasks(1), 1);
    assert_eq!(default_tasks(RUNS_PER_TASK), 1);
    assert_eq!(default_tasks(RUNS_PER_TASK + 1), 2);
    assert_eq!(default_tasks(10_000), 50);
}
