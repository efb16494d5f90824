# Config validation, wildcard constraints, discovery and the input functions the stages
# share. Each study's names come from its torch-free names module (synergy_elbow.studies.
# <study>.names); each rule's config slice is a typed model of the package
# (synergy_elbow.slices, studies.<study>.slices, closed_loop.slices) built in the rule.
import os
from pathlib import Path

from snakemake.logging import logger

from synergy_elbow import tracking
from synergy_elbow.angles import ELBOW, SHOULDER
from synergy_elbow.cohort.params import SESSIONS, CohortConfig, subject_ids
from synergy_elbow.codedeps import import_closure
from synergy_elbow.config import validate_config
from synergy_elbow.io.folder import Discovered, discover, load_options
from synergy_elbow.studies.study2.names import DRL

config.update(validate_config(config))

ROOT = Path(workflow.basedir)
PKG = ROOT / "src" / "synergy_elbow"
RAW = config["data"]["folder"].rstrip("/")
PROTOCOLS = config["data"]["protocols"]
SYNTHETIC = config["data"]["source"] == "synthetic"
VARIANTS = list(config["synergies"]["variants"])
IMPORT_OPTIONS = load_options(config["data"]["importer"])

tracking.configure_environment(
    config["mlflow"], os.getcwd(), spool=Path("results/mlflow/spool").resolve()
)


wildcard_constraints:
    protocol="P[123]",
    subject="[A-Za-z0-9_-]+",
    session="[A-Za-z0-9_-]+",
    variant="[A-Za-z0-9_-]+",


def _discover(protocol):
    """One protocol's recordings and subjects without elbow: the cohort's, or the folder's."""
    if not SYNTHETIC:
        return discover(RAW, protocol, options=IMPORT_OPTIONS)
    cohort = CohortConfig.model_validate(config["data"]["synthetic"])
    ids = subject_ids(cohort, protocol)
    files = {
        (s, k): f"{RAW}/{protocol}/{s}/{k}.csv" for s in ids for k in SESSIONS[protocol]
    }
    amputees = ids[cohort.subjects.get(protocol, 0) :]
    return Discovered(
        files=files, without_elbow={s: "synthetic amputee" for s in amputees}
    )


DISCOVERED = {p: _discover(p) for p in PROTOCOLS}
for _p, _found in DISCOVERED.items() if not SYNTHETIC else ():
    for _s, _why in _found.without_elbow.items():
        logger.info(f"{_p} {_s}: no elbow angles ({_why}); treated as an amputee")


def subjects(protocol):
    return DISCOVERED[protocol].subjects()


def sessions(protocol, subject):
    return DISCOVERED[protocol].sessions(subject)


def has_elbow(protocol, subject):
    """Whether a subject's recordings carry elbow angles (amputees' do not)."""
    return subject not in DISCOVERED[protocol].without_elbow


def elbow_subjects(protocol):
    return [s for s in subjects(protocol) if has_elbow(protocol, s)]


for _study, _needed in (("study1", 1), ("study2", 2), ("study3", 1)):
    _p = config[_study]["protocol"]
    if _p in PROTOCOLS and len(elbow_subjects(_p)) < _needed:
        raise ValueError(
            f"{_study} runs on {_p} (data.protocols), which needs at least {_needed} "
            f"subject(s) with elbow angles; {RAW}/{_p} has {elbow_subjects(_p)}"
        )


def required_columns(wildcards):
    """The angle columns a recording must provide (its check step fails naming the file
    and the column otherwise): the shoulder, the elbow for a subject with elbow data, and
    the inputs of a study that runs on its protocol."""
    columns = list(SHOULDER)
    if has_elbow(wildcards.protocol, wildcards.subject):
        columns += ELBOW
    if config["study2"]["protocol"] == wildcards.protocol:
        columns += config["study2"]["input_columns"]
    if config["study3"]["protocol"] == wildcards.protocol:
        columns += [c for cols in config["study3"]["inputs"].values() for c in cols]
    return list(dict.fromkeys(columns))


def script_code(script):
    """The package sources a rule's script can run (its import closure, computed from the
    code): a change to any of them re-runs the rule."""
    return [str(p) for p in import_closure(ROOT / "workflow_scripts" / script, PKG)]


def table_outputs(folder, names):
    """Named outputs of a rule's tables: ``table_<name>`` (Parquet) and ``csv_<name>``."""
    files = {f"table_{n}": f"{folder}/{n}.parquet" for n in names}
    return files | {f"csv_{n}": f"{folder}/{n}.csv" for n in names}


def as_report(path, **options):
    """A report-flagged output (a line may not start with report( outside a rule)."""
    return report(path, **options)


# Study 2's simulated subject: its rollout is written here and preprocessed like a human's.
DRL_SUBJECT = DRL
DRL_RAW = "results/study2/drl/raw"
DRL_SESSION = "s1"


def raw_recording(wildcards):
    """A recording and whichever sidecars it has (the cohort and the DRL rollout write both)."""
    generated = SYNTHETIC or wildcards.subject == DRL_SUBJECT
    root = DRL_RAW if wildcards.subject == DRL_SUBJECT else RAW
    stem = f"{root}/{wildcards.protocol}/{wildcards.subject}/{wildcards.session}"
    key = (wildcards.protocol, wildcards.subject, wildcards.session)
    files = {
        "recording": (
            f"{stem}.csv"
            if generated
            else DISCOVERED[wildcards.protocol].files[key[1:]]
        )
    }
    for key, path in (("events", f"{stem}.events.csv"), ("meta", f"{stem}.json")):
        if generated or os.path.exists(path):
            files[key] = path
    return files


def subject_movements(wildcards):
    if wildcards.subject == DRL_SUBJECT:
        keys = [DRL_SESSION]
    else:
        keys = sessions(wildcards.protocol, wildcards.subject)
    return [
        f"results/preprocess/{wildcards.protocol}/{wildcards.subject}/{k}.movements.parquet"
        for k in keys
    ]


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
