# Stage "ground_truth": per-frame object poses by the paper's chain.


rule ground_truth_sequence:
    input:
        raw=f"{RAW_DIR}/{{object}}-{{sequence}}",
        checked="results/ingest/{object}-{sequence}.json",
        kinect="results/calibration/kinect.json",
        sync="results/calibration/sync.json",
        objcal="results/calibration/objects/{object}.json",
    output:
        "results/ground_truth/{object}/{sequence}.parquet",
    params:
        max_gap_frames=config["calibration"]["gt_max_gap_frames"],
        smooth_ms=config["calibration"]["gt_smooth_ms"],
        smooth_order=config["calibration"]["gt_smooth_order"],
    log:
        "logs/ground_truth/{object}/{sequence}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/ground_truth.py"


rule ground_truth:
    input:
        expand("results/ground_truth/{object}/{sequence}.parquet", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
