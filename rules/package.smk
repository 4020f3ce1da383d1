# Stage "package": marker removal and one zarr sequence per (object, sequence), plus the index.


# one job per object: its sequences one after the other, one renderer start
# (sixdof.packaging.package_object_job); each sequence keeps its own marker-noise seed
rule package_object:
    input:
        raw=object_sequences_raw,
        gt=[f"results/ground_truth/{{object}}/{s}.parquet" for s in SEQUENCES],
        kinect="results/calibration/kinect.json",
        sync="results/calibration/sync.json",
        depth="results/calibration/depth_correction.json",
        objcal="results/calibration/objects/{object}.json",
        mesh=object_mesh,
    output:
        stores=[directory(f"results/sequences/{{object}}/{s}.zarr") for s in SEQUENCES],
        markers=[f"results/markers/{{object}}/{s}.npz" for s in SEQUENCES],
        sheets=[f"results/markers/{{object}}/{s}.png" for s in SEQUENCES],
        # written last: the object's stores, read by the tracking jobs instead of 27 store inputs each
        index="results/sequences/{object}/sequences.csv",
    params:
        window_px=config["package"]["marker_window_px"],
        noise_mm=config["package"]["marker_noise_mm"],
        tol_m=config["package"]["visibility_tol_m"],
        edge_px=config["package"]["marker_edge_px"],
        footprint_px=config["package"]["marker_footprint_px"],
        integration_ms=config["package"]["depth_integration_ms"],
        smooth_ms=config["calibration"]["gt_smooth_ms"],
        smooth_order=config["calibration"]["gt_smooth_order"],
        smooth_candidates=config["calibration"]["gt_smooth_candidates"],
        frames_per_shard=config["package"]["frames_per_shard"],
        seeds=lambda wc: [object_seed(f"markers:{wc.object}:{s}") for s in SEQUENCES],
        config_hash=CAPTURE_HASH,
    log:
        "logs/package/{object}.log",
    benchmark:
        "benchmarks/package/{object}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=10 + 5 * len(SEQUENCES),
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/package_object.py"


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
