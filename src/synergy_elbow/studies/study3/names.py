"""Study 3's names, for the DAG and the package alike (no numpy, no torch).

``model`` in study 3 is a model kind: ``p`` (a subject's P-Model), ``g`` (the G-Model) or
``gavg`` (the G-Model-AVG); ``inputs`` is an input-set name (``3dof``, ``6dof``) whose
columns the config's ``study3.inputs`` lists. A model file is ``<model>_<inputs>``.
"""

MODEL_LABELS = {"p": "P-Model", "g": "G-Model", "gavg": "G-Model-AVG"}
GENERIC_MODELS = ("g", "gavg")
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


def model_file(model: str, inputs: str) -> str:
    """The stem of a generic model's file, e.g. ``g_6dof``."""
    return f"{model}_{inputs}"
