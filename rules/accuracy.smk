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


if SIMULATED:

    rule marker_report:
        input:
            markers=expand("results/markers/{object}/{sequence}.npz", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
            truth=expand("resources/truth/{object}-{sequence}", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
            depth="results/calibration/depth_correction.json",
        output:
            csv="results/reports/markers.csv",
            md=report("results/reports/markers.md", category="Marker removal"),
        log:
            "logs/reports/markers.log",
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        conda:
            "../envs/sixdof.yaml"
        script:
            "../workflow_scripts/marker_report.py"


rule markers:
    input:
        ["results/reports/markers.md"] if SIMULATED else [],
