# Stage "simulate": the embedded default data. One job per capture session writes the raw logs
# a real rig writes (resources/raw/<session>/) and, apart, the hidden truth (resources/truth/),
# which only the accuracy reports may read.


if SIMULATED:

    rule simulate_session:
        input:
            meshes=session_objects,
            clutter=[OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS],
        output:
            raw=directory("resources/raw/{session}"),
            truth=directory("resources/truth/{session}"),
            contact="results/simulate/contact_sheets/{session}.png",
        params:
            seed=config["seed"],
            sim=config["simulate"],
            clutter={o: OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS},
        log:
            "logs/simulate/{session}.log",
        benchmark:
            "benchmarks/simulate/{session}.tsv"
        threads: 1
        resources:
            mem_mb=3000,
            runtime=30,
        conda:
            "../envs/sixdof.yaml"
        script:
            "../workflow_scripts/simulate_session.py"



rule simulate:
    input:
        expand("results/simulate/contact_sheets/{session}.png", session=SESSIONS if SIMULATED else []),
