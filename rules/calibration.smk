# Stages "ingest" and "calibration": parse and validate the raw logs, then the rig's calibration
# (pivot corners, synchronisation, Kinect, depth correction) and each object's calibration.
# Order: the depth correction needs the target's pose in the camera, so it follows the Kinect
# calibration; the object ICP needs corrected depth, so it comes last.


# one job per batch of sessions, as the simulator writes them: the rig's calibration sessions, and
# each object's object calibration and sequences (sixdof.capture.ingest_sessions); a failed batch
# names every damaged session's file in its log
rule ingest_calibration_sessions:
    input:
        raw=[f"{RAW_DIR}/{s}" for s in CALIB_SESSIONS],
    output:
        [f"results/ingest/{s}.json" for s in CALIB_SESSIONS],
    log:
        "logs/ingest/calibration.log",
    benchmark:
        "benchmarks/ingest/calibration.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5 + len(CALIB_SESSIONS),
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/ingest_sessions.py"


rule ingest_object_sessions:
    input:
        raw=object_sessions_raw,
    output:
        [f"results/ingest/{{object}}-{s}.json" for s in OBJECT_SESSION_SUFFIXES],
    log:
        "logs/ingest/{object}.log",
    benchmark:
        "benchmarks/ingest/{object}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5 + len(OBJECT_SESSION_SUFFIXES),
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/ingest_sessions.py"


rule ingest:
    input:
        expand("results/ingest/{session}.json", session=SESSIONS),


rule pivot_calibration:
    input:
        raw=expand("{raw}/calib_pivot_{k}", raw=RAW_DIR, k=range(config["capture"]["pivot_corners"])),
        checked=expand("results/ingest/calib_pivot_{k}.json", k=range(config["capture"]["pivot_corners"])),
    output:
        "results/calibration/pivot.json",
    log:
        "logs/calibration/pivot.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/pivot_calibration.py"


rule detect_board_corners:
    input:
        raw=f"{RAW_DIR}/calib_checkerboard",
        checked="results/ingest/calib_checkerboard.json",
    output:
        "results/calibration/board_corners.npz",
    log:
        "logs/calibration/board_corners.log",
    benchmark:
        "benchmarks/calibration/board_corners.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/detect_board_corners.py"


rule synchronisation:
    input:
        raw=f"{RAW_DIR}/calib_checkerboard",
        corners="results/calibration/board_corners.npz",
        pivot="results/calibration/pivot.json",
    output:
        "results/calibration/sync.json",
    params:
        search_s=config["calibration"]["sync_search_s"],
    log:
        "logs/calibration/sync.log",
    benchmark:
        "benchmarks/calibration/sync.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/synchronisation.py"


rule kinect_calibration:
    input:
        raw=f"{RAW_DIR}/calib_checkerboard",
        corners="results/calibration/board_corners.npz",
        pivot="results/calibration/pivot.json",
        sync="results/calibration/sync.json",
    output:
        "results/calibration/kinect.json",
    log:
        "logs/calibration/kinect.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/kinect_calibration.py"


rule depth_correction:
    input:
        raw=f"{RAW_DIR}/calib_depth_target",
        checked="results/ingest/calib_depth_target.json",
        kinect="results/calibration/kinect.json",
        sync="results/calibration/sync.json",
    output:
        "results/calibration/depth_correction.json",
    log:
        "logs/calibration/depth_correction.log",
    benchmark:
        "benchmarks/calibration/depth_correction.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/depth_correction.py"


rule object_calibration:
    input:
        unpack(object_calibration_inputs),
    output:
        calib="results/calibration/objects/{object}.json",
        overlay="results/calibration/objects/{object}_overlay.png",
    params:
        n_points=config["calibration"]["objcal_model_points"],
        seed=lambda wc: object_seed(f"objcal:{wc.object}"),
    log:
        "logs/calibration/object_{object}.log",
    benchmark:
        "benchmarks/calibration/object_{object}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/object_calibration.py"


rule calibration:
    input:
        "results/calibration/pivot.json",
        "results/calibration/sync.json",
        "results/calibration/kinect.json",
        "results/calibration/depth_correction.json",
        expand("results/calibration/objects/{object}.json", object=BENCHMARK_OBJECTS),
