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
