"""The README's promises: exactly two set-up commands, and CI runs the test one."""
import re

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
    assert targets <= local | {"all"} and {"tables", "plots", "score_tracker"} <= local
    assert not local & {"train_model", "track", "synthesize", "simulate_session", "package_sequence"}
