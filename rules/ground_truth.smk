# Stage "ground_truth": per-frame object poses by the paper's chain.


# one job per object: its sequences one after the other (sixdof.ground_truth.ground_truth_job)
rule ground_truth_object:
    input:
        raw=object_sequences_raw,
        checked=[f"results/ingest/{{object}}-{s}.json" for s in SEQUENCES],
        kinect="results/calibration/kinect.json",
        sync="results/calibration/sync.json",
        objcal="results/calibration/objects/{object}.json",
    output:
        [f"results/ground_truth/{{object}}/{s}.parquet" for s in SEQUENCES],
    params:
        max_gap_frames=config["calibration"]["gt_max_gap_frames"],
        smooth_ms=config["calibration"]["gt_smooth_ms"],
        smooth_order=config["calibration"]["gt_smooth_order"],
        smooth_candidates=config["calibration"]["gt_smooth_candidates"],
    log:
        "logs/ground_truth/{object}.log",
    benchmark:
        "benchmarks/ground_truth/{object}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5 + len(SEQUENCES) // 3,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/ground_truth.py"


rule ground_truth:
    input:
        expand("results/ground_truth/{object}/{sequence}.parquet", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
