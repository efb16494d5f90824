"""Study 3's names, for the DAG and the package alike (no numpy, no torch).

A model's ``kind`` is its family: ``p`` (a subject's P-Model), ``g`` (the G-Model) or
``gavg`` (the G-Model-AVG); ``inputs`` is an input-set name (``3dof``, ``6dof``) whose
columns the config's ``study3.inputs`` lists; ``model`` is a model's unique name in the
study (``model_name``), as in study 2. A generic model's file is ``<kind>_<inputs>``.
"""

KIND_LABELS = {"p": "P-Model", "g": "G-Model", "gavg": "G-Model-AVG"}
GENERIC_KINDS = ("g", "gavg")
# the subject name of the pooled data and its synergy space
GENERIC = "generic"
# the synergy-variant name of study 3's spaces in the weights tables
VARIANT = "study3"
# the live path's three cases (rule live_study3)
CASES = {
    "a": "zero-phase training, zero-phase test (offline)",
    "b": "zero-phase training, live path",
    "c": "causal training, live path",
}
# every table summarise_study3 writes, with its schema (synergy_elbow.tables)
TABLE_SCHEMAS = {
    "table_4_1": "study3_table_4_1",
    "training": "study3_training_table",
    "touch": "study3_touch_table",
    "similarity": "study3_similarity_table",
    "live_cases": "study3_live_cases_table",
    "live_amputee": "study3_live_amputee_table",
}
TABLES = tuple(TABLE_SCHEMAS)


def model_file(kind: str, inputs: str) -> str:
    """The stem of a generic model's file, e.g. ``g_6dof``."""
    return f"{kind}_{inputs}"


def model_name(kind: str, inputs: str, subject: str) -> str:
    """A model's unique name in the study: a generic model's file stem (``g_3dof``), a
    subject's P-Model ``p_<inputs>_<subject>`` (``p_3dof_S01``)."""
    stem = model_file(kind, inputs)
    return stem if kind in GENERIC_KINDS else f"{stem}_{subject}"


def kind_of(name: str) -> str:
    """The kind of a model or export name (``p_3dof_S01``: ``p``, ``g_6dof_ensemble``: ``g``)."""
    return name.partition("_")[0]
