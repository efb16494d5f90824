"""Running the workflow from tests: one snakemake command line for every workflow test."""

import re
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")


def snakemake(
    workdir: Path,
    *args: str,
    configfile: Path | None = None,
    check: bool = True,
    profile: str = "default",
    env: Mapping[str, str] | None = None,
) -> subprocess.CompletedProcess:
    """Run the repository's Snakefile in ``workdir`` with its config (targets go in args;
    they come before ``--configfile``, which takes several values), under the workflow
    profile ``profiles/<profile>`` and the environment ``env`` (default: this process's)."""
    cmd = [
        SNAKEMAKE,
        "-s",
        str(ROOT / "Snakefile"),
        "-d",
        str(workdir),
        "--workflow-profile",
        str(ROOT / "profiles" / profile),
        *args,
        "--configfile",
        str(configfile or workdir / "config.yaml"),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir, env=env)
    if check and done.returncode != 0:
        raise AssertionError(
            f"{' '.join(cmd)} failed:\n{done.stdout[-4000:]}\n{done.stderr[-8000:]}"
        )
    return done


def rule_blocks() -> dict[str, str]:
    """The text of every rule of the workflow, by rule name."""
    blocks = {}
    for smk in sorted((ROOT / "rules").glob("*.smk")):
        parts = re.split(r"(?m)^ *rule (\w+):\n", smk.read_text())
        blocks.update(dict(zip(parts[1::2], parts[2::2], strict=True)))
    return blocks


def rule_scripts() -> dict[str, Path]:
    """The script of every rule that has one, by rule name."""
    scripts = {}
    for name, text in rule_blocks().items():
        found = re.search(r'script:\n\s+"\.\./(workflow_scripts/\w+\.py)"', text)
        if found:
            scripts[name] = ROOT / found.group(1)
    return scripts
