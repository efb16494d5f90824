"""Study 2's model grid: names, kinds and whom each model is tested on (no torch, so the
Snakefile can build the DAG from it).

``DRL`` (DRL-Data only), ``HumanAvg_<S>`` (leave S out), ``Sparse_<S>`` and ``Hybrid_<S>``
(S's scarce data, with and without DRL-Data); see ``docs/study2.md``.
"""

from collections.abc import Sequence

DRL = "DRL"
KINDS = ("DRL", "HumanAvg", "Sparse", "Hybrid")
SCENARIO = {"DRL": "A", "HumanAvg": "A", "Sparse": "B", "Hybrid": "B"}
# every table statistics_study2 writes, with its schema (synergy_elbow.tables)
TABLE_SCHEMAS = {
    "scenario_a": "study2_scenario_a_table",
    "reach": "study2_reach_table",
    "table_3_1": "study2_table_3_1",
    "anova": "study2_anova_table",
    "similarity": "study2_similarity_table",
}
TABLES = tuple(TABLE_SCHEMAS)


def model_names(subjects: Sequence[str]) -> list[str]:
    """Every model of the study: DRL, then per subject HumanAvg, Sparse and Hybrid."""
    return [DRL] + [f"{kind}_{s}" for kind in KINDS[1:] for s in subjects]


def parse_model(name: str) -> tuple[str, str]:
    """``(kind, subject)`` of a model name; the DRL model's subject is ``DRL``."""
    if name == DRL:
        return DRL, DRL
    kind, _, subject = name.partition("_")
    if kind not in KINDS[1:] or not subject:
        raise ValueError(f"study2: unknown model name {name!r} (expected e.g. Sparse_S01)")
    return kind, subject


def evaluated_on(name: str, subjects: Sequence[str]) -> list[str]:
    """Whom a model is tested on: scenario A its held-out subject (DRL: all), B the others."""
    kind, subject = parse_model(name)
    if kind == DRL:
        return list(subjects)
    if kind == "HumanAvg":
        return [subject]
    return [s for s in subjects if s != subject]


def training_sources(name: str, subjects: Sequence[str]) -> dict[str, list[str]]:
    """Whose tables a model trains on, by table: ``averages`` (DRL: the rollout's;
    HumanAvg: every other subject's), ``movements`` (Sparse, Hybrid: the subject's own
    training session) and ``drl_movements`` (Hybrid: the rollout's movements)."""
    kind, subject = parse_model(name)
    if kind == DRL:
        return {"averages": [DRL]}
    if kind == "HumanAvg":
        return {"averages": [s for s in subjects if s != subject]}
    sources = {"movements": [subject]}
    if kind == "Hybrid":
        sources["drl_movements"] = [DRL]
    return sources
