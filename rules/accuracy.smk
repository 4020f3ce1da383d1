# Stage "accuracy": the recovered ground truth against the simulator's hidden truth. This is the
# only reader of resources/truth; for real recordings the stage is empty.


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
