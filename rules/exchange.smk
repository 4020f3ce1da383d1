# Stage "export" (the authors' release layout and BOP) and "import" (a downloaded release into
# the zarr format). Neither is part of `all`; run them by name.


rule export_release:
    input:
        stores=expand("results/sequences/{object}/{sequence}.zarr", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
        meshes=[OBJECTS.loc[o, "mesh_path"] for o in BENCHMARK_OBJECTS],
    output:
        directory("results/export/release"),
    params:
        objects=BENCHMARK_OBJECTS,
    log:
        "logs/export/release.log",
    threads: 2
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/export_release.py"


rule export_bop:
    input:
        stores=expand("results/sequences/{object}/{sequence}.zarr", object=BENCHMARK_OBJECTS, sequence=SEQUENCES),
        meshes=[OBJECTS.loc[o, "mesh_path"] for o in BENCHMARK_OBJECTS],
    output:
        directory("results/export/bop"),
    params:
        objects=BENCHMARK_OBJECTS,
    log:
        "logs/export/bop.log",
    threads: 2
    resources:
        mem_mb=3000,
        runtime=30,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/export_bop.py"


rule export:
    input:
        "results/export/release",
        "results/export/bop",


rule import_release_sequence:
    input:
        lambda wc: f"{config['exchange']['release_dir']}/{wc.object}_{wc.sequence}",
    output:
        directory("results/imported/{object}/{sequence}.zarr"),
    log:
        "logs/import/{object}/{sequence}.log",
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/sixdof.yaml"
    script:
        "../workflow_scripts/import_release.py"


rule import_release:
    input:
        [f"results/imported/{o}/{s}.zarr" for o, s in RELEASE_SEQUENCES],
