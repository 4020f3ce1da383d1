# Stage "synth": synthetic training pairs, one zarr store per object and sampling setting.


rule synth_backgrounds:
    input:
        synth_background_source,
    output:
        "results/synth/backgrounds.npz",
    params:
        simulated=config["synth"]["backgrounds"] == "simulated",
    log:
        "logs/synth/backgrounds.log",
    # the models gate the long tracking jobs: start them as early as their inputs allow
    priority: 10
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/synth_backgrounds.py"


rule synth_hands:
    """The hand-sprite bank of the holding hands (train.finetune_hands, train.hands)."""
    output:
        HAND_BANK,
    params:
        crop_px=config["synth"]["crop_px"],
        seed=object_seed("synth:hands"),
    log:
        "logs/synth/hands.log",
    priority: 10
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/synth_hands.py"


rule synthesize:
    input:
        mesh=dataset_mesh,
        info=dataset_info,
        backgrounds="results/synth/backgrounds.npz",
    output:
        directory("results/synth/{dataset}.zarr"),
    params:
        spec=pair_spec,
        n_pairs=config["synth"]["pairs_per_object"],
        chunk_pairs=config["synth"]["chunk_pairs"],
        shard_chunks=config["synth"]["shard_chunks"],
        seed=lambda wc: object_seed(f"synth:{wc.dataset}"),
    log:
        "logs/synth/{dataset}.log",
    benchmark:
        "benchmarks/synth/{dataset}.tsv"
    # the models gate the long tracking jobs: start them as early as their inputs allow
    priority: 10
    threads: config["synth"]["threads"]
    resources:
        mem_mb=lambda wc, threads: 1500 * threads,
        runtime=lambda wc: max(10, config["synth"]["pairs_per_object"] // 2000),
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/synthesize.py"


rule domain_gap:
    input:
        pairs=[f"results/synth/{d}.zarr" for d in GAP_DATASETS],
        sequences=expand("results/sequences/{object}/{sequence}.zarr", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
        meshes=[OBJECTS.loc[o, "mesh_path"] for o in BENCHMARK_OBJECTS],
        infos=expand("results/objects/{object}/model_info.json", object=BENCHMARK_OBJECTS),
    output:
        csv="results/reports/pairs_vs_captures.csv",
        md=report("results/reports/pairs_vs_captures.md", category="Reports", caption="../docs/report/pairs_vs_captures.rst"),
    params:
        objects=BENCHMARK_OBJECTS,
        n_sequences=len(SEQUENCES),
        crop_px=config["synth"]["crop_px"],
        margin=config["synth"]["margin"],
    log:
        "logs/synth/domain_gap.log",
    benchmark:
        "benchmarks/synth/domain_gap.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/domain_gap.py"


rule synth:
    input:
        expand("results/synth/{dataset}.zarr", dataset=sorted(set(DATASETS) | set(FOREST_DATASETS))),
        "results/reports/pairs_vs_captures.md",
