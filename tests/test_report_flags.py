"""Every figure and table of the studies is in the Snakemake report, each with a caption.

The rules are read from the parsed workflow (Snakemake's API, in a subprocess: parsing the
Snakefile sets the tracking environment), so a rule added later is covered as it lands.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Outputs a person reads: figures and markdown tables belong in the report.
READ_BY_PEOPLE = (".png", ".md", ".svg", ".pdf", ".html")
MIN_CAPTION_WORDS = 15

FLAGS = """
import json, sys
from pathlib import Path
from snakemake.api import SnakemakeApi
from snakemake.settings.types import ConfigSettings, OutputSettings, ResourceSettings

root = Path(sys.argv[1])
with SnakemakeApi(OutputSettings()) as api:
    workflow = api.workflow(
        resource_settings=ResourceSettings(),
        config_settings=ConfigSettings(configfiles=[root / "config.yaml"]),
        snakefile=root / "Snakefile",
        workdir=Path.cwd(),
    )._workflow
    outputs = []
    for rule in workflow.rules:
        for item in rule.output:
            flag = item.flags.get("report")
            caption = flag.caption if flag is not None else None
            outputs.append({"rule": rule.name, "path": str(item), "report": flag is not None,
                            "caption": str(caption) if caption else None})
    front = str(workflow.report_text) if workflow.report_text else None
print("FLAGS" + json.dumps({"outputs": outputs, "front": front}))
"""


@pytest.fixture(scope="module")
def flags(tmp_path_factory) -> dict:
    workdir = tmp_path_factory.mktemp("flags")
    done = subprocess.run(
        [sys.executable, "-c", FLAGS, str(ROOT)],
        capture_output=True,
        text=True,
        cwd=workdir,
        env={**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"},
    )
    line = next((x for x in done.stdout.splitlines() if x.startswith("FLAGS")), None)
    assert line, f"parsing the workflow failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return json.loads(line.removeprefix("FLAGS"))


def _caption_problem(path: Path) -> str | None:
    """Why a caption file does not describe its result (None when it does)."""
    if not path.is_file():
        return "missing"
    if path.resolve().parent != ROOT / "report":
        return "not under report/"
    text = re.sub(r"\{\{[^}]*\}\}", "X", path.read_text())  # Jinja fields count as words
    if re.search(r"\b(TODO|FIXME|TBD|lorem)\b", text, flags=re.I):
        return "a placeholder"
    words = len(text.split())
    return f"{words} words" if words < MIN_CAPTION_WORDS else None


def test_the_workflow_has_report_outputs(flags):
    assert sum(o["report"] for o in flags["outputs"]) >= 10


def test_every_figure_and_table_for_people_is_in_the_report(flags):
    missing = [
        f"{o['rule']}: {o['path']}"
        for o in flags["outputs"]
        if o["path"].startswith("results/")
        and o["path"].endswith(READ_BY_PEOPLE)
        and not o["report"]
    ]
    assert not missing, "outputs not flagged report(...):\n" + "\n".join(missing)


def test_every_report_output_has_a_caption_that_describes_it(flags):
    problems = []
    for o in flags["outputs"]:
        if not o["report"]:
            continue
        problem = "no caption" if o["caption"] is None else _caption_problem(Path(o["caption"]))
        if problem:
            problems.append(f"{o['rule']}: {o['path']}: caption {o['caption']} {problem}")
    assert not problems, "\n".join(problems)


def test_the_report_has_a_front_page(flags):
    assert flags["front"], "the Snakefile declares no report: text"
    assert _caption_problem(Path(flags["front"])) is None
