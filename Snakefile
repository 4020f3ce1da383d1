# 6-DOF object-tracker benchmark: from raw rig logs to the scored tables of Garon et al. (ECCV 2018).
# Stages are included below, one file each; `snakemake --cores 2 <stage>` runs one stage alone.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


report: "docs/report/workflow.rst"


include: "rules/common.smk"


# the headless OpenGL platform (EGL, else OSMesa), probed once for the jobs this run starts: they
# inherit PYOPENGL_PLATFORM. Dry runs, --lint and --report never probe; a job started elsewhere (a
# cluster node) probes for itself when it first renders (sixdof.render.get_renderer).
onstart:
    from sixdof.render import select_platform

    select_platform()


# cheap jobs run where Snakemake runs, not through a cluster's queue; the stage targets have no job
localrules:
    all,
    objects,
    simulate,
    ingest,
    calibration,
    ground_truth,
    accuracy,
    package,
    markers,
    export,
    import_release,
    synth,
    train,
    pretrain,
    evaluate,
    gather_models_info,
    models_report,
    dataset_index,
    tables,
    plots,


include: "rules/objects.smk"
include: "rules/simulate.smk"
include: "rules/calibration.smk"
include: "rules/ground_truth.smk"
include: "rules/package.smk"
include: "rules/exchange.smk"
include: "rules/accuracy.smk"
include: "rules/synth.smk"
include: "rules/train.smk"
include: "rules/evaluate.smk"


rule all:
    default_target: True
    input:
        rules.objects.input,
        rules.simulate.input,
        rules.calibration.input,
        rules.ground_truth.input,
        rules.accuracy.input,
        rules.package.input,
        rules.markers.input,
        rules.synth.input,
        rules.train.input,
        rules.evaluate.input,
