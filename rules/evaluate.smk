# Stage "evaluate": every tracker on every sequence under the paper's protocols, scored in the same
# job (per-frame scores of one tracker and object), Tables 2 and 3, the plots. Trackers:
# sixdof.plan.tracker_plan (docs/tracking.md).


rule track:
    input:
        sequences=object_sequence_sheet,
        model=tracker_model,
        iterations=tracker_iterations,
        mesh=object_mesh,
        info="results/objects/{object}/model_info.json",
    output:
        predictions=expand("results/predictions/{{tracker}}/{{object}}/{sequence}.parquet", sequence=SEQUENCES),
        scores="results/scores/{tracker}/{object}.parquet",
    wildcard_constraints:
        tracker=_one_of(RUN_TRACKERS),
    params:
        entry=lambda wc: TRACKERS[wc.tracker],
        evaluate=lambda wc: tracker_settings(TRACKERS[wc.tracker], config["evaluate"]),
        sequences=SEQUENCES,
    log:
        "logs/track/{tracker}/{object}.log",
    benchmark:
        "benchmarks/track/{tracker}/{object}.tsv"
    threads: config["evaluate"]["threads"]
    resources:
        mem_mb=3000,
        runtime=60,
        gpu=lambda wc: config["evaluate"]["gpus"] if TRACKERS[wc.tracker]["kind"] == "deep" else 0,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/track.py"


rule import_predictions:
    input:
        sequences=object_sequence_sheet,
        csv=external_csvs,
    output:
        predictions=expand("results/predictions/{{tracker}}/{{object}}/{sequence}.parquet", sequence=SEQUENCES),
        scores="results/scores/{tracker}/{object}.parquet",
    wildcard_constraints:
        tracker=_one_of(EXTERNAL_TRACKERS),
    params:
        entry=lambda wc: TRACKERS[wc.tracker],
        evaluate=lambda wc: tracker_settings(TRACKERS[wc.tracker], config["evaluate"]),
        sequences=SEQUENCES,
    log:
        "logs/track/{tracker}/{object}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/import_predictions.py"


rule tables:
    input:
        table3=tracker_scores(TABLE3_TRACKERS),
        table2=tracker_scores(TABLE2_TRACKERS),
    output:
        table3=multiext("results/tables/table3", ".csv", ".md", ".tex"),
        table3_html=report("results/tables/table3.html", category="Tables", caption="../docs/report/table3.rst"),
        table2=multiext("results/tables/table2", ".csv", ".md", ".tex"),
        table2_html=report("results/tables/table2.html", category="Tables", caption="../docs/report/table2.rst"),
        speed=multiext("results/tables/speed", ".csv", ".md", ".tex"),
        speed_html=report("results/tables/speed.html", category="Tables", caption="../docs/report/speed.rst"),
        gt_speeds=multiext("results/tables/speeds", ".csv", ".md", ".tex", ".html"),
        findings=report("results/tables/findings.md", category="Tables", caption="../docs/report/findings.rst"),
    params:
        labels={t: e["label"] for t, e in TRACKERS.items()},
        settings={t: TRACKERS[t]["setting"] for t in TABLE2_TRACKERS},
    log:
        "logs/tables/tables.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/tables.py"


rule plots:
    input:
        tracker_scores(TABLE3_TRACKERS),
    output:
        occlusion=report("results/plots/error_vs_occlusion.png", category="Plots", caption="../docs/report/plots.rst"),
        speed=report("results/plots/error_vs_speed.png", category="Plots", caption="../docs/report/plots.rst"),
        jitter=report("results/plots/jitter.png", category="Plots", caption="../docs/report/plots.rst"),
    params:
        labels={t: e["label"] for t, e in TRACKERS.items()},
    log:
        "logs/plots/plots.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/plots.py"


rule export_predictions:
    input:
        unpack(tracker_predictions),
    output:
        directory("results/export/predictions/{tracker}"),
    log:
        "logs/export/predictions_{tracker}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/export_predictions.py"


rule evaluate:
    input:
        rules.tables.output,
        rules.plots.output,
