# Stage "simulate": the embedded default data. Per capture session the simulator writes the raw logs
# a real rig writes (resources/raw/<session>/) and, apart, the hidden truth (resources/truth/),
# which only the accuracy reports may read.


if SIMULATED:

    # one job per batch of sessions (an object's, and the rig's calibration sessions): the
    # imports, OpenGL probe and renderer are set up once per batch, not once per session
    # (sixdof.simulate.run_sessions_job)
    rule simulate_calibration_sessions:
        input:
            clutter=[OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS],
        output:
            raw=[directory(f"resources/raw/{s}") for s in CALIB_SESSIONS],
            truth=[directory(f"resources/truth/{s}") for s in CALIB_SESSIONS],
            contact=[f"results/simulate/contact_sheets/{s}.png" for s in CALIB_SESSIONS],
        params:
            sessions=CALIB_SESSIONS,
            seed=config["seed"],
            sim=config["simulate"],
            clutter={o: OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS},
        log:
            "logs/simulate/calibration.log",
        benchmark:
            "benchmarks/simulate/calibration.tsv"
        threads: 1
        resources:
            mem_mb=3000,
            runtime=10 + 5 * len(CALIB_SESSIONS),
        conda:
            "../envs/sixdof.yaml"
        script:
            "../workflow_scripts/simulate_sessions.py"

    rule simulate_object_sessions:
        input:
            meshes=object_mesh,
            clutter=[OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS],
        output:
            raw=[directory(f"resources/raw/{{object}}-{s}") for s in OBJECT_SESSION_SUFFIXES],
            truth=[directory(f"resources/truth/{{object}}-{s}") for s in OBJECT_SESSION_SUFFIXES],
            contact=[f"results/simulate/contact_sheets/{{object}}-{s}.png" for s in OBJECT_SESSION_SUFFIXES],
        params:
            sessions=lambda wc: [f"{wc.object}-{s}" for s in OBJECT_SESSION_SUFFIXES],
            seed=config["seed"],
            sim=config["simulate"],
            clutter={o: OBJECTS.loc[o, "mesh_path"] for o in CLUTTER_OBJECTS},
        log:
            "logs/simulate/{object}.log",
        benchmark:
            "benchmarks/simulate/{object}.tsv"
        threads: 1
        resources:
            mem_mb=3000,
            runtime=10 + 5 * len(OBJECT_SESSION_SUFFIXES),
        conda:
            "../envs/sixdof.yaml"
        script:
            "../workflow_scripts/simulate_sessions.py"


rule simulate:
    input:
        expand("results/simulate/contact_sheets/{session}.png", session=SESSIONS if SIMULATED else []),
