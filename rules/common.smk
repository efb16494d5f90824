# Config validation, wildcard constraints, grid lists and input functions.
import os
from pathlib import Path

from synergy_elbow.config import validate_config
from synergy_elbow.cohort.params import SESSIONS, CohortConfig, subject_ids
from synergy_elbow import tracking
from synergy_elbow.codedeps import import_closure
from synergy_elbow.io import available_columns, read_meta, sidecar_paths
from synergy_elbow.io.folder import discover_recordings, load_options
from synergy_elbow.study2_grid import DRL, evaluated_on, model_names, parse_model

config.update(validate_config(config))

ROOT = Path(workflow.basedir)
PKG = ROOT / "src" / "synergy_elbow"
RAW = config["data"]["folder"].rstrip("/")
PROTOCOLS = config["data"]["protocols"]
SYNTHETIC = config["data"]["source"] == "synthetic"
VARIANTS = list(config["synergies"]["variants"])
ELBOW = ("el_x", "el_y")
IMPORT_OPTIONS = load_options(config["data"]["importer"])

tracking.configure_environment(config["mlflow"], os.getcwd())


wildcard_constraints:
    protocol="P[123]",
    subject="[A-Za-z0-9_-]+",
    session="[A-Za-z0-9_-]+",
    variant="[A-Za-z0-9_-]+",


def _discover(protocol):
    """(subject, session) pairs of one protocol: from the cohort config or the folder."""
    if SYNTHETIC:
        cohort = CohortConfig.model_validate(config["data"]["synthetic"])
        return [
            (s, k) for s in subject_ids(cohort, protocol) for k in SESSIONS[protocol]
        ]
    found = discover_recordings(RAW, protocol)
    FOLDER_FILES.update({(protocol, s, k): path for s, k, path in found})
    return [(s, k) for s, k, _ in found]


# What one synthetic recording reads: the cohort's parameters, not how many subjects it has
# (those only decide which recordings exist), so a new subject leaves the others' alone.
COHORT_RECORDING_CFG = {
    k: v
    for k, v in config["data"]["synthetic"].items()
    if k not in ("subjects", "amputees")
}
FOLDER_FILES = {}
RECORDINGS = {p: _discover(p) for p in PROTOCOLS}


def subjects(protocol):
    return sorted({s for s, _ in RECORDINGS[protocol]})


def sessions(protocol, subject):
    return sorted(k for s, k in RECORDINGS[protocol] if s == subject)


def has_elbow(protocol, subject):
    """Whether a subject's recordings carry elbow angles (amputees' do not)."""
    if SYNTHETIC:
        return not subject.startswith("A")
    path = FOLDER_FILES[(protocol, subject, sessions(protocol, subject)[0])]
    if read_meta(sidecar_paths(path)["meta"]).get("amputee", False):
        return False
    return all(c in available_columns(path, **IMPORT_OPTIONS) for c in ELBOW)


def elbow_subjects(protocol):
    return [s for s in subjects(protocol) if has_elbow(protocol, s)]


def script_code(script):
    """The package sources a rule's script can run (its import closure, computed from the
    code): a change to any of them re-runs the rule."""
    return [str(p) for p in import_closure(ROOT / "workflow_scripts" / script, PKG)]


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
    files = {"recording": f"{stem}.csv" if generated else FOLDER_FILES[key]}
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


# --- study 1 ----------------------------------------------------------------------------
S1 = config["study1"]
S1_SUBJECTS = elbow_subjects(S1["protocol"]) if S1["protocol"] in PROTOCOLS else []
S1_TRACE = S1["trace_subject"] or (S1_SUBJECTS[0] if S1_SUBJECTS else "none")
S1_MODELS = [
    f"{m}_M{layers}_I{n}"
    for n in S1["inputs"]
    for m in S1["methodologies"]
    for layers in S1["layers"]
]
S1_TABLES = ["table_2_3", "table_2_4", "table_2_5", "table_2_5_tukey"] + [
    name
    for group in (
        ["table_2_6", "table_2_7", "table_2_8"],
        ["table_2_9", "table_2_10", "table_2_11"],
    )[: len(S1["cross_subject"]["inputs"])]
    for name in group
]
S1_TRAIN_CFG = {
    **{k: S1[k] for k in ("methodologies", "layers", "inputs", "window", "train_on")},
    **{k: S1[k] for k in ("lstm", "training")},
    "train_session": config["preprocess"]["train_session"][S1["protocol"]],
}


def study1_inputs(wildcards):
    """A study-1 subject's averages, scaling, synergy weights and test (and train) movements."""
    base = f"results/preprocess/{S1['protocol']}/{wildcards.subject}"
    files = {
        "averages": f"{base}/averages.parquet",
        "scaling": f"{base}/scaling.parquet",
        "weights": f"results/synergies/{S1['protocol']}/{wildcards.subject}/weights.parquet",
        "test": f"{base}/{S1['test_session']}.movements.parquet",
    }
    if S1["train_on"] == "movements":
        files["train"] = f"{base}/{S1_TRAIN_CFG['train_session']}.movements.parquet"
    return files


# --- study 2 ----------------------------------------------------------------------------
S2 = config["study2"]
S2_ON = S2["protocol"] in PROTOCOLS
S2_SUBJECTS = elbow_subjects(S2["protocol"]) if S2_ON else []
S2_TRACE = S2["trace_subject"] or (S2_SUBJECTS[0] if S2_SUBJECTS else "none")
S2_TRAIN = config["preprocess"]["train_session"][S2["protocol"]]
S2_MODELS = model_names(S2_SUBJECTS) if S2_ON else []
S2_PRE = f"results/preprocess/{S2['protocol']}"
S2_RAW_DRL = f"{DRL_RAW}/{S2['protocol']}/{DRL_SUBJECT}/{DRL_SESSION}"


def study2_inputs(wildcards):
    """A study-2 model's training data and the test movements of whom it is tested on."""
    kind, subject = parse_model(wildcards.model)
    if kind in ("DRL", "HumanAvg"):
        given = (
            [DRL_SUBJECT] if kind == "DRL" else [s for s in S2_SUBJECTS if s != subject]
        )
        files = {"averages": [f"{S2_PRE}/{s}/averages.parquet" for s in given]}
    else:
        files = {"movements": f"{S2_PRE}/{subject}/{S2_TRAIN}.movements.parquet"}
        if kind == "Hybrid":
            files["drl_movements"] = (
                f"{S2_PRE}/{DRL_SUBJECT}/{DRL_SESSION}.movements.parquet"
            )
    files["test"] = [
        f"{S2_PRE}/{s}/{S2['test_session']}.movements.parquet"
        for s in evaluated_on(wildcards.model, S2_SUBJECTS)
    ]
    return files


# --- study 3 ----------------------------------------------------------------------------
S3 = config["study3"]
S3_ON = S3["protocol"] in PROTOCOLS
S3_SUBJECTS = elbow_subjects(S3["protocol"]) if S3_ON else []
S3_AMPUTEES = (
    [s for s in subjects(S3["protocol"]) if s not in S3_SUBJECTS] if S3_ON else []
)
S3_INPUTS = list(S3["inputs"])
S3_GENERIC = ["g", "gavg"]
S3_TRAIN_SESSION = config["preprocess"]["train_session"][S3["protocol"]]
S3_SESSIONS = [S3_TRAIN_SESSION] + ([S3["test_session"]] if S3["test_session"] else [])
S3_SPLIT = {
    **{k: S3[k] for k in ("protocol", "test_session", "test_repetitions", "inputs")},
    "train_session": S3_TRAIN_SESSION,
}
# What training one set of models reads (the P-Models are per subject: no subject list).
S3_MODEL_CFG = {
    **S3_SPLIT,
    **{
        k: S3[k]
        for k in (
            "synergy_dofs",
            "components",
            "window",
            "network",
            "training",
            "train_stride",
        )
    },
    "n_samples": config["preprocess"]["n_samples"],
    "variance_threshold": config["synergies"]["variance_threshold"],
}
# What pooling the generic data reads: the subjects and how their repetitions are pooled.
S3_GENERIC_CFG = {
    **S3_MODEL_CFG,
    **{k: S3[k] for k in ("generic_repetitions", "average_time_base")},
    "fs_hz": config["preprocess"]["fs_hz"],
    "subjects": S3_SUBJECTS,
}
S3_EVAL_CFG = {
    **S3_SPLIT,
    "arm": S3["arm"],
    "fixed_arm": S3["fixed_arm"],
    "radius_m": S3["touch_radius_m"],
    "subjects": S3_SUBJECTS,
    "trace_subject": S3["trace_subject"] or (S3_SUBJECTS[0] if S3_SUBJECTS else "none"),
}
S3_GENERIC_MODELS = [
    f"results/study3/models/{m}_{i}.pt" for m in S3_GENERIC for i in S3_INPUTS
]
S3_TABLES = [
    "table_4_1",
    "training",
    "touch",
    "similarity",
    "live_cases",
    "live_amputee",
]


def s3_movements(subject, sessions=None):
    """A study-3 subject's movements of the given (default: train and test) sessions."""
    return [
        f"results/preprocess/{S3['protocol']}/{subject}/{k}.movements.parquet"
        for k in sessions or S3_SESSIONS
    ]


def s3_meta(subject):
    """A study-3 subject's recording sidecar (arm segments and target positions)."""
    return f"{RAW}/{S3['protocol']}/{subject}/{S3_TRAIN_SESSION}.json"


def s3_export_movements():
    """Movements the exported models are checked on: the first amputee's, else a subject's."""
    who = (S3_AMPUTEES or S3_SUBJECTS or ["none"])[0]
    return s3_movements(who, [S3_TRAIN_SESSION])[0]


# --- study 3 through the live path ------------------------------------------------------
S3_LIVE = S3["live"]
S3_TEST_SESSION = S3["test_session"] or S3_TRAIN_SESSION
S3_LIVE_CFG = {
    "filter": config["preprocess"]["filter"],
    "fs_hz": config["preprocess"]["fs_hz"],
    "live": {
        k: S3_LIVE[k]
        for k in (
            "input_bound_deg",
            "rom_deg",
            "max_jump",
            "resync_frames",
            "unsure_sd_deg",
        )
    },
}
S3_ENSEMBLE = S3_LIVE["ensemble"]
S3_MEMBERS = list(range(2, S3_ENSEMBLE["members"] + 1))
S3_ENSEMBLE_NAME = f"{S3_ENSEMBLE['model']}_ensemble" if S3_MEMBERS else None
S3_EXPORTS = S3["export"] + ([S3_ENSEMBLE_NAME] if S3_ENSEMBLE_NAME else [])
S3_MODEL_DIR = {
    "zero_phase": "results/study3/models",
    "causal": "results/study3/live/models",
}


def s3_recording(subject, session):
    """A study-3 subject's raw recording (what a live stream would carry)."""
    from types import SimpleNamespace

    keys = SimpleNamespace(protocol=S3["protocol"], subject=subject, session=session)
    return raw_recording(keys)["recording"]


def s3_export_sources():
    """Model files of the exports: trained on the configured input filter; the ensemble's
    first member is its export's own model."""
    folder = S3_MODEL_DIR[S3_LIVE["train_filter"]]
    files = {f"model_{n}": f"{folder}/{n}.pt" for n in S3["export"]}
    for m in S3_MEMBERS:
        files[f"member_{m}"] = (
            f"results/study3/live/ensemble/{S3_LIVE['train_filter']}/"
            f"{S3_ENSEMBLE['model']}_m{m}.pt"
        )
    return files


def s3_live_subjects(names, session, sessions=None):
    """Named inputs of subjects streamed through the live path: the raw recording of
    ``session``, the movements of ``sessions`` (default all) and the sidecar of each."""
    files = {}
    for s in names:
        files[f"recording_{s}"] = s3_recording(s, session)
        files[f"movements_{s}"] = s3_movements(s, sessions)
        files[f"meta_{s}"] = s3_meta(s)
    return files


def s3_healthy_inputs():
    """The able-bodied subjects' movements and sidecars, named ``healthy_<kind>_<subject>``
    (the amputee's fingertip paths are compared with their average)."""
    return {
        f"healthy_{kind}_{s}": path
        for s in S3_SUBJECTS
        for kind, path in (("movements", s3_movements(s)), ("meta", s3_meta(s)))
    }


# --- closed loop ---------------------------------------------------------------------------
_unknown = sorted(
    set(S3["closed_loop"]["subjects"] or []) - set(S3_SUBJECTS + S3_AMPUTEES)
)
if _unknown:
    raise ValueError(
        f"config key study3.closed_loop.subjects: {_unknown} are not P3 subjects "
        f"({S3_SUBJECTS + S3_AMPUTEES})"
    )
S3_CLOSED_LOOP = [
    s
    for s in S3_SUBJECTS + S3_AMPUTEES
    if S3["closed_loop"]["subjects"] is None or s in S3["closed_loop"]["subjects"]
]
S3_ANIMATED = S3["closed_loop"]["animation_subject"] or (
    S3_CLOSED_LOOP[0] if S3_CLOSED_LOOP else "none"
)
