# Config validation, wildcard constraints, discovery and the input functions the stages
# share. Each study's names come from its torch-free names module (synergy_elbow.studies.
# <study>.names); each rule's config slice is a typed model of the package
# (synergy_elbow.slices, studies.<study>.slices, closed_loop.slices) built in the rule.
#
# What this file does when Snakemake parses the workflow (on every parse: the run's, a dry
# run's, and each job's own on a cluster), all here and nowhere else, each on purpose:
# - the config is validated and completed with its schema's defaults in place (as
#   snakemake.utils.validate(..., set_default=True) does), so every rule's slice reads a
#   complete config and an unknown or mistyped key fails before any job;
# - the tracking settings are exported to the environment (tracking.configure_environment):
#   every job, local or on a cluster, inherits the store's URI and the one invocation id its
#   runs are grouped under; nothing is written;
# - the dataset is discovered (Dataset.of): the cohort's names from the config, or the
#   data folder's listing, Snakemake's glob_wildcards done with the importer's rules, with
#   each recording's sidecar and column header (which subjects have elbow angles decides
#   the DAG). No recording's samples are read, so a re-parse costs the listing and a
#   header a file, not the data.
import os
from pathlib import Path

from snakemake.logging import logger

from synergy_elbow.plumbing import jobserver, tracking
from synergy_elbow.plumbing.codedeps import import_closure
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.plumbing.dataset import Dataset
from synergy_elbow.studies.study2.names import DRL_SUBJECT_PATTERN, is_drl_subject

config.update(validate_config(config))

ROOT = Path(workflow.basedir)
PKG = ROOT / "src" / "synergy_elbow"
RAW = config["data"]["folder"].rstrip("/")
PROTOCOLS = config["data"]["protocols"]
SYNTHETIC = config["data"]["source"] == "synthetic"
VARIANTS = list(config["synergies"]["variants"])

tracking.configure_environment(
    config["mlflow"], os.getcwd(), spool=Path("results/mlflow/spool").resolve()
)


wildcard_constraints:
    protocol="P[123]",
    subject="[A-Za-z0-9_-]+",
    session="[A-Za-z0-9_-]+",
    variant="[A-Za-z0-9_-]+",
    drl=DRL_SUBJECT_PATTERN,


# Discovery: the cohort's recordings, or the folder's (synergy_elbow.plumbing.dataset); it fails when
# a study's protocol has too few subjects with elbow angles or a subject lacks a session;
# an entry of the folder it skips (a bad name, a broken link) is one warning line.
DATASET = Dataset.of(config)
for _note in DATASET.notes():
    logger.info(_note)
for _warning in DATASET.warnings():
    logger.warning(_warning)
subjects = DATASET.subjects
sessions = DATASET.sessions
has_elbow = DATASET.has_elbow
elbow_subjects = DATASET.elbow_subjects


def required_columns(wildcards):
    """The angle columns a recording must provide (its check step fails otherwise)."""
    return DATASET.required_columns(wildcards.protocol, wildcards.subject)


def script_code(script):
    """The package sources a rule's script can run (its import closure, computed from the
    code): a change to any of them re-runs the rule."""
    return [str(p) for p in import_closure(ROOT / "workflow_scripts" / script, PKG)]


def table_outputs(folder, names):
    """Named outputs of a rule's tables: ``table_<name>`` (Parquet) and ``csv_<name>``."""
    files = {f"table_{n}": f"{folder}/{n}.parquet" for n in names}
    return files | {f"csv_{n}": f"{folder}/{n}.csv" for n in names}


def named(role, names, path):
    """``<role>_<name>`` -> ``path(name)`` for each of ``names``: inputs or outputs a script
    reads by name (``smk.input.<role>_<name>``), never by list order."""
    return {f"{role}_{n}": path(n) for n in names}


def as_report(path, **options):
    """A report-flagged output (a line may not start with report( outside a rule)."""
    return report(path, **options)


# Study 2's simulated subjects (DRL1, DRL2, ...: one per SAC run): each rollout is written
# here and preprocessed like a human's recording.
DRL_RAW = "results/study2/drl/raw"
DRL_SESSION = "s1"


def raw_recording(wildcards):
    """A recording and whichever sidecars it has (a DRL rollout writes both)."""
    if not is_drl_subject(wildcards.subject):
        return DATASET.recording(
            wildcards.protocol, wildcards.subject, wildcards.session
        )
    stem = f"{DRL_RAW}/{wildcards.protocol}/{wildcards.subject}/{wildcards.session}"
    return {
        "recording": f"{stem}.csv",
        "events": f"{stem}.events.csv",
        "meta": f"{stem}.json",
    }


def preprocessed(protocol, subject, session):
    """A recording's movements, as rule preprocess_recording writes them (every stage names
    them so; called once the rule is defined)."""
    return rules.preprocess_recording.output.movements.format(
        protocol=protocol, subject=subject, session=session
    )


def subject_movements(wildcards):
    if is_drl_subject(wildcards.subject):
        keys = [DRL_SESSION]
    else:
        keys = sessions(wildcards.protocol, wildcards.subject)
    return [preprocessed(wildcards.protocol, wildcards.subject, k) for k in keys]


def per_subject(pattern, protocols=None, elbow_only=False):
    """Expand a results pattern over every subject of the given protocols."""
    out = []
    for p in protocols or PROTOCOLS:
        for s in elbow_subjects(p) if elbow_only else subjects(p):
            out.append(pattern.format(protocol=p, subject=s))
    return out


def synergy_figures(kind):
    return [
        as_report(
            f"results/synergies/{{protocol}}/{{subject}}/{variant}_{kind}.png",
            caption=f"../report/synergy_{kind}.rst",
            category="Synergies",
            subcategory="{protocol} {subject}",
        )
        for variant in VARIANTS
    ]
