# Stage "objects": per-object derived data (model info, surface samples, a rendered preview).


rule prepare_object:
    input:
        mesh=object_mesh,
    output:
        info="results/objects/{object}/model_info.json",
        points="results/objects/{object}/surface_points.npz",
        preview="results/objects/{object}/preview.png",
    params:
        n_points=config["objects_stage"]["surface_points"],
        preview_px=config["objects_stage"]["preview_px"],
        seed=lambda wc: object_seed(f"surface:{wc.object}"),
    log:
        "logs/objects/{object}.log",
    benchmark:
        "benchmarks/objects/{object}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/prepare_object.py"


rule objects:
    input:
        expand("results/objects/{object}/preview.png", object=ALL_OBJECTS),
        "results/objects/models_info.json",


rule gather_models_info:
    input:
        expand("results/objects/{object}/model_info.json", object=ALL_OBJECTS),
    output:
        "results/objects/models_info.json",
    log:
        "logs/objects/gather_models_info.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/gather_models_info.py"
