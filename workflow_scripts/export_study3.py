"""Rule export_study3: generic models to TorchScript for the real-time service (SPEC §8)."""

import pandas as pd

from synergy_elbow.logs import configure_logging
from synergy_elbow.study3_eval import export_checked
from synergy_elbow.tables import read_table, write_table
from synergy_elbow.tracking import log_run


def main(smk) -> None:
    configure_logging(smk.log[0])
    cfg = smk.params.cfg
    movements = read_table(smk.input.movements, "movements")
    rows = [
        export_checked(model, out, movements, name=name)
        for name, model, out in zip(cfg["export"], smk.input.models, smk.output.models, strict=True)
    ]
    table = pd.DataFrame(rows)
    write_table(table, smk.output.check, "study3_export", config=cfg, inputs=smk.input.models)
    log_run(
        stage="study3",
        rule="export_study3",
        params=cfg,
        metrics={f"max_abs_diff_deg.{r['name']}": r["max_abs_diff_deg"] for r in rows},
    )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821  (injected by Snakemake)
