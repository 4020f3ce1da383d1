# Stages "ground_truth" (per-frame object poses by the paper's chain) and "accuracy" (the only
# reader of the simulator's hidden truth; absent for real recordings).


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


if SIMULATED:

    rule accuracy_report:
        input:
            truth=expand("resources/truth/{session}", session=SESSIONS),
            sync="results/calibration/sync.json",
            kinect="results/calibration/kinect.json",
            pivot="results/calibration/pivot.json",
            depth="results/calibration/depth_correction.json",
            objcal=expand("results/calibration/objects/{object}.json", object=BENCHMARK_OBJECTS),
            gt=expand("results/ground_truth/{object}/{sequence}.parquet", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
        output:
            csv="results/reports/accuracy.csv",
            md=report("results/reports/accuracy.md", category="Ground-truth accuracy"),
        params:
            objects=BENCHMARK_OBJECTS,
            sequences=SEQUENCES,
        log:
            "logs/reports/accuracy.log",
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        conda:
            "../envs/sixdof.yaml"
        script:
            "../workflow_scripts/accuracy_report.py"


rule accuracy:
    input:
        ["results/reports/accuracy.md"] if SIMULATED else [],
