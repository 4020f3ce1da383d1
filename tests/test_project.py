"""The README's promises: exactly two set-up commands, and CI runs the test one."""
import os
import re
from pathlib import Path

from conftest import ROOT


def setup_commands():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Set-up"):]
    section = section[:section.index("\n## ", 5)]
    return re.findall(r"```bash\n(.*?)\n```", section, re.S)


def test_readme_has_two_setup_commands():
    cmds = setup_commands()
    assert len(cmds) == 2
    assert all(c.startswith("bash scripts/setup.sh && ") for c in cmds)
    assert "snakemake --cores 2" in cmds[0]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci/run").read_text().strip().splitlines()
    assert ci[-1] == setup_commands()[1]


def rule_bodies():
    """``{rule name: body text}`` of every rule in rules/*.smk."""
    bodies = {}
    for f in sorted((ROOT / "rules").glob("*.smk")):
        text = f.read_text()
        for m in re.finditer(r"^( *)rule (\w+):\n((?:\1    .*\n|\n)*)", text, re.M):
            bodies[m.group(2)] = m.group(3)
    return bodies


def test_the_workflow_profile_limits_scheduler_wakeups_without_throttling_submissions():
    """profiles/default sets Snakemake's job-rate limit, whose timespan is also the period of the
    scheduler's re-evaluation timers (README, "Set-up"): long enough to keep the rounds few,
    and a count that no submission burst of the cluster profile reaches."""
    import yaml
    from snakemake.settings.types import MaxJobsPerTimespan

    default = yaml.safe_load((ROOT / "profiles/default/config.yaml").read_text())
    limit = MaxJobsPerTimespan.parse_choice(default["max-jobs-per-timespan"])
    assert limit.timespan >= 10
    slurm = yaml.safe_load((ROOT / "profiles/slurm/config.yaml").read_text())
    assert limit.max_jobs >= slurm["jobs"]
    assert set(default) == {"max-jobs-per-timespan"}  # the machine-specific settings stay in local / slurm


def test_every_job_declares_its_cluster_resources():
    bodies = rule_bodies()
    jobs = {name: b for name, b in bodies.items() if "script:" in b or "shell:" in b}
    targets = set(bodies) - set(jobs)
    assert len(jobs) > 25
    for name, body in jobs.items():
        for key in ("log:", "threads:", "mem_mb=", "runtime="):
            assert key in body, f"rule {name} lacks {key}"
    for name in ("train_model", "track"):
        assert "gpu=" in jobs[name], name
    # stage targets (no job) and cheap gathering jobs run where Snakemake runs
    snakefile = (ROOT / "Snakefile").read_text()
    local = set(re.search(r"localrules:\n((?:    \w+,\n)+)", snakefile).group(1).replace(",", "").split())
    assert targets <= local | {"all"} and {"tables", "plots"} <= local
    assert not local & {"train_model", "track", "synthesize", "simulate_object_sessions", "package_object"}


def test_the_wheel_declares_its_dependencies_and_imports(tmp_path):
    """``pip install .`` gives a package that imports: the wheel holds every module and schema,
    and its metadata requires every third-party distribution that ``src/sixdof`` imports."""
    import ast
    import importlib.metadata as md
    import re
    import shutil
    import subprocess
    import sys
    import zipfile

    proj = tmp_path / "proj"  # built from a copy: setuptools writes build/ and *.egg-info beside the sources
    shutil.copytree(ROOT / "src", proj / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", proj)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(proj)], check=True, capture_output=True)
    wheel = next(tmp_path.glob("sixdof-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        meta = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
        z.extractall(tmp_path / "site")
    modules = sorted(p.relative_to(ROOT / "src").with_suffix("").as_posix().replace("/", ".")
                     for p in (ROOT / "src/sixdof").rglob("*.py"))
    assert all(f"{m.replace('.', '/')}.py" in names for m in modules)
    assert {p.name for p in (ROOT / "src/sixdof/schemas").glob("*.yaml")} <= {Path(n).name for n in names}
    required = {re.split(r"[<>=!;\[ ]", line.split(":", 1)[1].strip())[0].lower().replace("_", "-")
                for line in meta.splitlines() if line.startswith("Requires-Dist:")}
    imported = set()
    for p in (ROOT / "src/sixdof").rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split(".")[0])
    dists = md.packages_distributions()
    third = {m for m in imported if m not in sys.stdlib_module_names and m != "sixdof"}
    undeclared = {m: dists.get(m) for m in third
                  if not {d.lower().replace("_", "-") for d in dists.get(m, [m])} & required}
    assert not undeclared, f"imported by src/sixdof but not in pyproject.toml's dependencies: {undeclared}"
    code = ("import importlib, sixdof, sys; assert sixdof.__file__.startswith(sys.argv[1]), sixdof.__file__; "
            "[importlib.import_module(m) for m in sys.argv[2:]]; from sixdof.formats import schema; schema('session')")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "site"), *modules], check=True,
                   env={**os.environ, "PYTHONPATH": str(tmp_path / "site")})


def test_config_reference_is_generated_from_the_schema_and_lists_every_key():
    import importlib.util

    spec = importlib.util.spec_from_file_location("config_reference", ROOT / "scripts/config_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = (ROOT / "docs/config.md").read_text()
    assert text == mod.render(), "docs/config.md is stale: run scripts/config_reference.py"
    from sixdof.formats import schema

    def keys(node, prefix=""):
        for k, sub in node.get("properties", {}).items():
            yield prefix + k
            yield from keys(sub, f"{prefix}{k}.")

    missing = [k for k in keys(schema("config")) if f"| `{k}` |" not in text]
    assert not missing and len(list(keys(schema("config")))) > 100


def test_ruff_is_clean():
    """pyflakes, import order and bugbear over the package, tests, scripts and workflow scripts
    (settings in pyproject.toml)."""
    import subprocess
    import sys

    ruff = Path(sys.executable).with_name("ruff")
    proc = subprocess.run([str(ruff), "check", "src", "tests", "scripts", "workflow_scripts"], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
