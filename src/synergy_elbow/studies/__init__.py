"""The three studies of SPEC §6-§8, one package each with the same roles:
``names`` (torch-free, what the DAG is built from), ``data``, ``train``, ``evaluate``,
``stats`` (tables and summaries) and ``figures``. No study imports another."""
