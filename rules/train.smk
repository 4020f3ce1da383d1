# Stage "train": one job per model of the plan (sixdof.plan.model_plan).


rule train_model:
    input:
        stores=model_stores,
        init=model_init,
        hands=model_hands,
    output:
        model=directory("results/models/{model}"),
        curve=report("results/training/{model}.png", category="Training", caption="../docs/report/training_curve.rst"),
    params:
        plan=lambda wc: MODEL_PLAN[wc.model],
        train=TRAIN_SETTINGS,
        seed=lambda wc: object_seed(f"train:{wc.model}"),
        checkpoint_dir="resources/checkpoints/{model}",
    log:
        "logs/train/{model}.log",
    benchmark:
        "benchmarks/train/{model}.tsv"
    # the models gate the long tracking jobs: start them as early as their inputs allow
    priority: 10
    threads: config["train"]["threads"]
    resources:
        mem_mb=lambda wc, threads: 2000 + 1000 * threads,
        runtime=lambda wc: 30 + 2 * config["train"]["epochs"] * max(1, config["synth"]["pairs_per_object"] // 10000),
        gpu=config["train"]["gpus"],
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/train_model.py"


rule models_report:
    input:
        [model_dir(MODEL_PLAN, m) for m in MODEL_PLAN],
    output:
        csv="results/reports/models.csv",
        md=report("results/reports/models.md", category="Training", caption="../docs/report/models.rst"),
    params:
        names=list(MODEL_PLAN),
    log:
        "logs/train/models_report.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/models_report.py"


rule closed_loop:
    """The deep tracker's closed loop on held-out synthetic pairs of one object, and the iterations
    per frame it chooses (evaluate.iterations: auto; sixdof.closed_loop)."""
    input:
        model=looped_model,
        store=looped_store,
        mesh=object_mesh,
        info="results/objects/{object}/model_info.json",
    output:
        "results/closed_loop/{model}/{object}.json",
    params:
        max_iterations=config["evaluate"]["max_iterations"],
        pairs=config["evaluate"]["closed_loop_pairs"],
        pose_samples=config["evaluate"]["pose_samples"],
        depth_check=looped_depth_check,
    log:
        "logs/train/closed_loop/{model}/{object}.log",
    benchmark:
        "benchmarks/train/closed_loop/{model}/{object}.tsv"
    priority: 10
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/closed_loop.py"


rule train_forest:
    """The Tan et al. 2015 tracker's forest of one object: fitted on its synthetic pair store
    (sampler, Dt and Dr of evaluate.tan2015), saved as plain arrays (sixdof.trackers.tan2015);
    the tracking jobs load it."""
    input:
        pairs=forest_pairs,
    output:
        directory("results/forests/tan2015_{object}"),
    params:
        tan2015=forest_settings(config["evaluate"]),
        seed=lambda wc: object_seed(f"track:tan2015:{wc.object}"),
    log:
        "logs/train/tan2015_{object}.log",
    benchmark:
        "benchmarks/train/tan2015_{object}.tsv"
    priority: 10
    threads: config["evaluate"]["threads"]
    resources:
        mem_mb=3000,
        runtime=30,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/train_forest.py"


rule train:
    input:
        expand("results/models/{model}", model=trained_models(MODEL_PLAN)),
        expand("results/forests/tan2015_{object}", object=BENCHMARK_OBJECTS if config["evaluate"]["tan2015"]["enabled"] else []),
        CLOSED_LOOPS,
        "results/reports/models.md",


# A pretrained model (config/pretrain.yaml: generic; config/pretrain_garon2017.yaml:
# garon2017_generic): the model and its provenance, to copy into data/pretrained/ (README,
# "Pretrained model"); train.init: pretrained starts from it.
rule export_pretrained:
    input:
        "results/models/{pretrained}",
    output:
        directory("results/pretrained/{pretrained}"),
    params:
        config_files=lambda wc: [str(f) for f in workflow.configfiles],
    log:
        "logs/train/export_pretrained_{pretrained}.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/export_pretrained.py"


rule pretrain:
    input:
        expand("results/pretrained/{pretrained}", pretrained=PRETRAINED_MODELS),
