# Stage "package": marker removal and one zarr sequence per (object, sequence), plus the index.


rule package_sequence:
    input:
        raw=f"{RAW_DIR}/{{object}}-{{sequence}}",
        gt="results/ground_truth/{object}/{sequence}.parquet",
        kinect="results/calibration/kinect.json",
        sync="results/calibration/sync.json",
        depth="results/calibration/depth_correction.json",
        objcal="results/calibration/objects/{object}.json",
        mesh=object_mesh,
    output:
        store=directory("results/sequences/{object}/{sequence}.zarr"),
        markers="results/markers/{object}/{sequence}.npz",
        sheet="results/markers/{object}/{sequence}.png",
    params:
        window_px=config["package"]["marker_window_px"],
        noise_mm=config["package"]["marker_noise_mm"],
        tol_m=config["package"]["visibility_tol_m"],
        edge_px=config["package"]["marker_edge_px"],
        integration_ms=config["package"]["depth_integration_ms"],
        smooth_ms=config["calibration"]["gt_smooth_ms"],
        smooth_order=config["calibration"]["gt_smooth_order"],
        frames_per_shard=config["package"]["frames_per_shard"],
        seed=lambda wc: object_seed(f"markers:{wc.object}:{wc.sequence}"),
        config_hash=CAPTURE_HASH,
    log:
        "logs/package/{object}/{sequence}.log",
    benchmark:
        "benchmarks/package/{object}/{sequence}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/package_sequence.py"


rule dataset_index:
    input:
        expand("results/sequences/{object}/{sequence}.zarr", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
    output:
        "results/sequences/index.csv",
    log:
        "logs/package/index.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/dataset_index.py"


rule package:
    input:
        "results/sequences/index.csv",
